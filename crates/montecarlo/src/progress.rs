//! Progress on stderr: a bar on a terminal, plain lines otherwise.

use std::io::IsTerminal;
use std::sync::Mutex;
use std::time::{Duration, Instant};

use indicatif::{ProgressBar, ProgressStyle};

use crate::Progress;

/// Plain-line interval.
const LOG_EVERY: Duration = Duration::from_secs(30);

struct LogState {
    done: u64,
    last_line: Instant,
    next_mark: u64,
}

enum Mode {
    Bar(ProgressBar),
    Log(Mutex<LogState>),
    Off,
}

/// Counts samples as they finish.
pub(crate) struct Reporter {
    mode: Mode,
    total: u64,
    start: Instant,
}

fn fmt_duration(s: f64) -> String {
    if !s.is_finite() {
        return "?".into();
    }
    let s = s.round() as u64;
    match s {
        0..=59 => format!("{s}s"),
        60..=3599 => format!("{}m{:02}s", s / 60, s % 60),
        _ => format!("{}h{:02}m", s / 3600, (s % 3600) / 60),
    }
}

impl Reporter {
    /// A reporter for `total` samples to compute (`reused` are already done).
    pub(crate) fn new(progress: Progress, total: u64, reused: u64, what: &str) -> Self {
        let start = Instant::now();
        let terminal = std::io::stderr().is_terminal();
        let mode = match progress {
            Progress::Off => Mode::Off,
            Progress::Auto if terminal => {
                let bar = ProgressBar::new(total);
                let style = ProgressStyle::with_template(
                    "{prefix} [{elapsed_precise}] {wide_bar} {pos}/{len} samples  {per_sec}  ETA {eta}",
                )
                .unwrap_or_else(|_| ProgressStyle::default_bar());
                bar.set_style(style);
                bar.set_prefix(what.to_string());
                Mode::Bar(bar)
            }
            _ => Mode::Log(Mutex::new(LogState {
                done: 0,
                last_line: start,
                next_mark: total.div_ceil(10).max(1),
            })),
        };
        if !matches!(mode, Mode::Off) && reused > 0 {
            eprintln!("{what}: {reused} samples already in the journal, {total} to compute");
        }
        Reporter { mode, total, start }
    }

    /// One more sample done.
    pub(crate) fn inc(&self, what: &str) {
        match &self.mode {
            Mode::Bar(b) => b.inc(1),
            Mode::Log(state) => {
                let mut s = state.lock().unwrap_or_else(|e| e.into_inner());
                s.done += 1;
                let now = Instant::now();
                if s.done >= s.next_mark
                    || now.duration_since(s.last_line) >= LOG_EVERY
                    || s.done == self.total
                {
                    while s.next_mark <= s.done {
                        s.next_mark += self.total.div_ceil(10).max(1);
                    }
                    s.last_line = now;
                    let el = now.duration_since(self.start).as_secs_f64();
                    let rate = s.done as f64 / el.max(1e-9);
                    let eta = (self.total - s.done) as f64 / rate;
                    eprintln!(
                        "{what}: {}/{} samples ({:.0} %), {rate:.2} samples/s, elapsed {}, ETA {}",
                        s.done,
                        self.total,
                        100.0 * s.done as f64 / self.total.max(1) as f64,
                        fmt_duration(el),
                        fmt_duration(eta)
                    );
                }
            }
            Mode::Off => {}
        }
    }

    /// Clears the bar.
    pub(crate) fn finish(&self) {
        if let Mode::Bar(b) = &self.mode {
            b.finish_and_clear();
        }
    }
}
