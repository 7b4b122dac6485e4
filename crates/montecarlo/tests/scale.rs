//! Batches whose memory does not grow with their size (issue 17): the
//! accumulators against exact statistics, and the determinism of jobs,
//! shards and resume at sizes where the sketches are in use.

use montecarlo::accum::{Column, RegressionAcc};
use montecarlo::{SKETCH_ALPHA, merge, run_batch_file};

use super::*;

/// A portable stream of uniforms in [0, 1).
struct Xs(u64);

impl Xs {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        (self.0.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// The order statistic a sketched quantile approximates:
/// rank `floor(q (n - 1))` of the sorted values.
fn order_statistic(sorted: &[f64], q: f64) -> f64 {
    sorted[(q * (sorted.len() - 1) as f64) as usize]
}

/// Past its exact limit a column's quantiles are within the sketch's
/// relative accuracy of the order statistics, and its count, mean,
/// standard deviation, minimum and maximum are those of all the values.
#[test]
fn sketched_columns_keep_their_stated_accuracy() {
    for (seed, limit) in [(1u64, 1000u64), (7, 0), (99, 20_000)] {
        let mut g = Xs(0x9E37_79B9_7F4A_7C15 ^ seed);
        // Long-tailed and spanning decades, like convergence times and
        // energies: exp of a uniform over [-3, 9].
        let values: Vec<f64> = (0..50_000).map(|_| (12.0 * g.next() - 3.0).exp()).collect();
        let mut c = Column::new(limit);
        values.iter().for_each(|v| c.push(*v));
        c.push(f64::NAN);
        assert_eq!(c.sketched(), limit < 50_000);
        let mut sorted = values.clone();
        sorted.sort_by(f64::total_cmp);
        let st = c.stats().unwrap();
        let exact = montecarlo::stats::Stats::of(&values).unwrap();
        assert_eq!((st.n, st.min, st.max), (exact.n, exact.min, exact.max));
        assert!((st.mean - exact.mean).abs() <= 1e-12 * exact.mean.abs());
        assert!((st.std.unwrap() - exact.std.unwrap()).abs() <= 1e-9 * exact.std.unwrap());
        for q in [0.01, 0.05, 0.25, 0.5, 0.75, 0.95, 0.99] {
            let got = c.quantile(q).unwrap();
            if c.sketched() {
                let want = order_statistic(&sorted, q);
                assert!(
                    (got - want).abs() <= SKETCH_ALPHA * want.abs(),
                    "q = {q}: {got} against {want}"
                );
            } else {
                assert_eq!(got, montecarlo::quantile_sorted(&sorted, q).unwrap());
            }
        }
        // The histogram's points weigh as many values as there are.
        let (_, w) = c.histogram_points();
        if c.sketched() {
            assert!((w.iter().sum::<f64>() - 50_000.0).abs() < 1e-6);
        }
    }
}

/// The regression from accumulated co-moments equals faer's QR of the
/// rows it never kept: coefficients and R², a regressor without variance
/// left out, a rank-deficient design undetermined.
#[test]
fn regression_from_moments_equals_the_qr_of_the_rows() {
    let mut g = Xs(42);
    let n = 800;
    let rows: Vec<[f64; 4]> = (0..n)
        .map(|_| {
            [
                1.0 + 0.3 * (g.next() - 0.5),
                1.0 + 0.3 * (g.next() - 0.5),
                1.0,
                1.0 + 0.3 * (g.next() - 0.5),
            ]
        })
        .collect();
    let y: Vec<f64> = rows
        .iter()
        .map(|x| 2.0 * x[0] - x[3] + 0.05 * (g.next() - 0.5))
        .collect();
    let fit = |limit: u64, dup: bool| {
        let mut acc = RegressionAcc::new(4, limit);
        for (x, y) in rows.iter().zip(&y) {
            let mut x = *x;
            if dup {
                x[1] = x[0];
            }
            acc.push(x.into_iter(), *y);
        }
        acc.fit()
    };
    let (qr, mom) = (fit(u64::MAX, false).unwrap(), fit(0, false).unwrap());
    assert_eq!((qr.n, mom.n), (n, n));
    assert!((qr.r2 - mom.r2).abs() < 1e-9, "{} {}", qr.r2, mom.r2);
    assert!(qr.r2 > 0.99);
    for (a, b) in qr.coefficients.iter().zip(&mom.coefficients) {
        match (a, b) {
            (Some(a), Some(b)) => assert!((a - b).abs() < 1e-9, "{a} {b}"),
            (None, None) => {}
            other => panic!("{other:?}"),
        }
    }
    assert_eq!(mom.coefficients[2], None, "the constant regressor");
    assert!(
        fit(u64::MAX, true).is_none() && fit(0, true).is_none(),
        "rank deficient"
    );
}

/// At a size where the quantiles, the envelope and the regression come from
/// the accumulators (exact statistics up to 2 samples, 24 flown): one and
/// two workers, three shards merged, and a killed batch resumed give the
/// same bytes; the journal is in sample order; the summary says how its
/// quantiles were computed and they are within the stated accuracy.
#[test]
fn at_sketch_sizes_jobs_shards_and_resume_give_the_same_bytes() {
    let root = temp_dir("sketch-sizes");
    let scenario = short_paper(&root, 35.0);
    let n = 24;
    // Exact up to 2 samples: every shard of 8 is sketched before the merge.
    let small = |dir: &Path, jobs: usize| {
        let mut c = cfg(dir, n, jobs);
        c.exact_up_to = 2;
        c
    };
    let one = run_batch_file(&scenario, &small(&root.join("one"), 1)).unwrap();
    run_batch_file(&scenario, &small(&root.join("two"), 2)).unwrap();
    assert_same_files(&root.join("one"), &root.join("two"));
    let s = one.summary.unwrap();
    assert_eq!(s.quantiles.method, "ddsketch");
    assert_eq!(s.quantiles.relative_accuracy, Some(SKETCH_ALPHA));
    // Shards of the same batch, merged.
    let dirs: Vec<PathBuf> = (0..3).map(|i| root.join(format!("s{i}"))).collect();
    for (i, d) in dirs.iter().enumerate() {
        let c = small(d, 1).shard(Shard::new(i as u64, 3).unwrap());
        let r = run_batch_file(&scenario, &c).unwrap();
        let q = r.summary.unwrap().quantiles;
        assert_eq!(
            (q.method.as_str(), q.envelope.as_str()),
            ("ddsketch", "ddsketch")
        );
    }
    merge(
        &dirs,
        &root.join("merged"),
        Progress::Off,
        TableFormat::Auto,
    )
    .unwrap();
    assert_same_files(&root.join("one"), &root.join("merged"));
    // Killed after 10 samples, resumed.
    let killed = root.join("killed");
    let mut c = small(&killed, 2);
    c.stop_after = Some(10);
    assert!(!run_batch_file(&scenario, &c).unwrap().complete);
    c.stop_after = None;
    assert_eq!(run_batch_file(&scenario, &c).unwrap().reused, 10);
    assert_same_files(&root.join("one"), &killed);
    // The journal of two workers is in sample order.
    let mut records = journal_records(&root.join("two"));
    let order: Vec<u64> = records.iter().map(|r| r.sample).collect();
    assert_eq!(order, (0..n).collect::<Vec<_>>());
    // The sketched quantiles against the exact ones of samples.csv.
    let csv = std::fs::read_to_string(root.join("one/samples.csv")).unwrap();
    let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    for (c, cs) in s.controllers.iter().enumerate() {
        let mut t: Vec<f64> = csv
            .lines()
            .skip(1)
            .map(|l| l.split(',').collect::<Vec<_>>())
            .filter(|r| r[col("label")] == cs.label)
            .filter_map(|r| r[col("convergence_time_s")].parse().ok())
            .collect();
        t.sort_by(f64::total_cmp);
        let st = cs.convergence_time_s.unwrap();
        assert_eq!(st.n, t.len(), "controller {c}");
        for (q, got) in [(0.05, st.p5), (0.5, st.p50), (0.95, st.p95)] {
            let want = order_statistic(&t, q);
            assert!(
                (got - want).abs() <= SKETCH_ALPHA * want,
                "{q}: {got} {want}"
            );
        }
    }
    // A journal out of order is refused, naming the record.
    records.swap(3, 4);
    let bad = root.join("bad");
    std::fs::create_dir_all(bad.join("journal")).unwrap();
    std::fs::copy(
        root.join("two/journal/manifest.json"),
        bad.join("journal/manifest.json"),
    )
    .unwrap();
    let frames: Vec<u8> = records
        .iter()
        .flat_map(|r| montecarlo::journal::encode_record(r).unwrap())
        .collect();
    std::fs::write(bad.join("journal/samples.bin"), frames).unwrap();
    let e = run_batch_file(&scenario, &small(&bad, 1))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("samples.bin: record 4 (byte "),
        "names the record: {e}"
    );
    assert!(e.contains("sample 4 where sample 3 belongs"), "{e}");
    let _ = std::fs::remove_dir_all(&root);
}

/// `diverged.csv` lists every diverged run (the NTSMC with the paper's
/// gains diverges on some airships within 15 s); `summary.json` counts them
/// and lists the same ones.
#[test]
fn every_diverged_run_is_listed_in_its_file() {
    let root = temp_dir("diverged");
    let mut s = Scenario::paper();
    s.name = "paper-ntsmc".into();
    s.sim.t_end_s = 15.0;
    s.controllers.truncate(1);
    let path = root.join("ntsmc.ron");
    std::fs::write(&path, s.to_ron()).unwrap();
    let r = run_batch_file(&path, &cfg(&root.join("b"), 24, 2)).unwrap();
    let summary = r.summary.unwrap();
    let csv = std::fs::read_to_string(root.join("b/diverged.csv")).unwrap();
    let rows: Vec<&str> = csv.lines().skip(1).collect();
    assert!(summary.diverged_total > 0, "some airship diverges");
    assert_eq!(rows.len(), summary.diverged_total);
    assert_eq!(summary.diverged.len(), summary.diverged_total);
    for (row, d) in rows.iter().zip(&summary.diverged) {
        assert!(
            row.starts_with(&format!("{},{},", d.sample, d.label)),
            "{row}"
        );
    }
    assert!(csv.starts_with("sample,label,t_s,why,"));
    let _ = std::fs::remove_dir_all(&root);
}

/// The journal holds no envelope; the batch state beside it does. A
/// journal that runs past its state (a kill between two checkpoints) is
/// cut back to it and the rest flown again, to the same bytes; a state
/// that covers more than the journal is refused.
#[test]
fn a_journal_past_its_state_is_cut_back_and_resumed() {
    let root = temp_dir("state");
    let scenario = short_paper(&root, 35.0);
    let n = 12;
    run_batch_file(&scenario, &cfg(&root.join("whole"), n, 2)).unwrap();
    let dir = root.join("b");
    let state = dir.join("journal/state.ron");
    let mut c = cfg(&dir, n, 2);
    c.stop_after = Some(4);
    run_batch_file(&scenario, &c).unwrap();
    let at4 = std::fs::read(&state).unwrap();
    c.stop_after = Some(5);
    run_batch_file(&scenario, &c).unwrap();
    let journal = journal_records(&dir);
    assert_eq!(journal.len(), 9);
    assert!(
        journal
            .iter()
            .flat_map(|r| &r.runs)
            .all(|r| r.envelope.is_empty()),
        "no envelope in the journal"
    );
    // Killed after sample 8 was journalled but before the state said so.
    std::fs::write(&state, &at4).unwrap();
    c.stop_after = None;
    let r = run_batch_file(&scenario, &c).unwrap();
    assert_eq!((r.reused, r.computed), (4, 8));
    assert_same_files(&root.join("whole"), &dir);
    // A state ahead of its journal is another batch's.
    let other = root.join("other");
    let mut c = cfg(&other, n, 1);
    c.stop_after = Some(2);
    run_batch_file(&scenario, &c).unwrap();
    std::fs::copy(
        dir.join("journal/state.ron"),
        other.join("journal/state.ron"),
    )
    .unwrap();
    let e = run_batch_file(&scenario, &cfg(&other, n, 1))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("state covers 12 samples") && e.contains("journal holds 2"),
        "{e}"
    );
    let _ = std::fs::remove_dir_all(&root);
}

/// Values that all sit near one bin's edge: the sketched quantiles stay
/// within the values' range (a bin's representative alone would fall below
/// the minimum).
#[test]
fn sketched_quantiles_stay_within_the_values() {
    let mut c = Column::new(0);
    for i in 0..1000 {
        c.push(0.707_518_1 + 1e-12 * i as f64);
    }
    let st = c.stats().unwrap();
    assert!(
        st.min <= st.p5 && st.p5 <= st.p50 && st.p50 <= st.p95 && st.p95 <= st.max,
        "{st:?}"
    );
}

/// A near-dependent design (one factor an affine copy of another, up to
/// rounding) is undetermined from the moments, as it is for the QR.
#[test]
fn a_dependent_design_is_undetermined_from_the_moments() {
    let mut g = Xs(5);
    let mut acc = RegressionAcc::new(2, 0);
    let mut rows = RegressionAcc::new(2, u64::MAX);
    for _ in 0..500 {
        let x0 = 1.0 + 0.3 * (g.next() - 0.5);
        let x1 = 2.0 * x0 - 0.4;
        let y = x0 + 0.1 * g.next();
        acc.push([x0, x1].into_iter(), y);
        rows.push([x0, x1].into_iter(), y);
    }
    assert!(rows.fit().is_none(), "the QR");
    assert!(acc.fit().is_none(), "the moments");
}

/// A histogram drawn from a sketch is smooth where the data are: values
/// uniform on [5, 10] fill every one of 60 bins evenly (no comb of the
/// sketch's 2 % bins).
#[test]
fn a_sketched_histogram_has_no_comb() {
    let mut g = Xs(11);
    let mut c = Column::new(0);
    for _ in 0..100_000 {
        c.push(5.0 + 5.0 * g.next());
    }
    let (v, w) = c.histogram_points();
    let mut bins = [0.0; 60];
    for (x, w) in v.iter().zip(&w) {
        bins[(((x - 5.0) / 5.0 * 60.0) as usize).min(59)] += w;
    }
    let expect = 100_000.0 / 60.0;
    assert!(
        bins.iter().all(|b| (b - expect).abs() < 0.35 * expect),
        "{bins:?}"
    );
}

/// Records without a state are refused, not silently dropped.
#[test]
fn a_journal_without_its_state_is_refused() {
    let root = temp_dir("no-state");
    let scenario = short_paper(&root, 1.0);
    let dir = root.join("b");
    let mut c = cfg(&dir, 6, 1);
    c.stop_after = Some(3);
    run_batch_file(&scenario, &c).unwrap();
    std::fs::remove_file(dir.join("journal/state.ron")).unwrap();
    let e = run_batch_file(&scenario, &cfg(&dir, 6, 1))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("missing, but the journal holds 3 samples"),
        "{e}"
    );
    assert_eq!(journal_records(&dir).len(), 3, "nothing cut");
    let _ = std::fs::remove_dir_all(&root);
}

/// A group much slower than the rest (held 2 s by the test hook) fills the
/// buffer of records waiting for it to its cap and no further: the worker
/// behind it waits instead of flying on, and the bytes are those of a
/// batch without the slow group.
#[test]
fn a_slow_group_fills_the_waiting_buffer_to_its_cap_and_no_further() {
    let root = temp_dir("cap");
    let scenario = short_paper(&root, 0.2);
    let n = 400;
    run_batch_file(&scenario, &cfg(&root.join("plain"), n, 2)).unwrap();
    let mut c = cfg(&root.join("held"), n, 2);
    c.hold_first_group = Some(std::time::Duration::from_secs(2));
    let lanes = c.isa.lanes();
    let held = run_batch_file(&scenario, &c).unwrap();
    assert_eq!(held.waiting_cap, 16 * 2 * lanes);
    assert!(n as usize > held.waiting_cap + 2 * lanes);
    assert!(
        held.peak_waiting >= held.waiting_cap && held.peak_waiting < held.waiting_cap + 2 * lanes,
        "{} records waited, the cap is {}",
        held.peak_waiting,
        held.waiting_cap
    );
    assert_same_files(&root.join("plain"), &root.join("held"));
    let _ = std::fs::remove_dir_all(&root);
}

/// A resume reads only what `journal/state.ron` covers, and only once the
/// state is this journal's: a zero-filled tail after it (a power cut) is
/// cut unread; a state whose length is not a frame boundary, whose count
/// is off, or which is another shard's (same sizes, other records) is
/// refused before anything is cut or written.
#[test]
fn a_resume_trusts_only_the_checked_prefix_of_its_journal() {
    use montecarlo::journal::{read_checkpoint, write_checkpoint};
    let root = temp_dir("prefix");
    let scenario = short_paper(&root, 0.5);
    let n = 8;
    run_batch_file(&scenario, &cfg(&root.join("straight"), n, 1)).unwrap();
    let dir = root.join("b");
    let mut c = cfg(&dir, n, 1);
    c.stop_after = Some(4);
    run_batch_file(&scenario, &c).unwrap();
    let journal = dir.join("journal/samples.bin");
    let mut f = std::fs::OpenOptions::new()
        .append(true)
        .open(&journal)
        .unwrap();
    std::io::Write::write_all(&mut f, &[0u8; 4096]).unwrap();
    drop(f);
    let r = run_batch_file(&scenario, &cfg(&dir, n, 1)).unwrap();
    assert_eq!((r.reused, r.computed), (4, 4));
    assert_same_files(&root.join("straight"), &dir);
    // A state off by a byte, or by a record: refused, the journal intact.
    let state = read_checkpoint(&dir).unwrap().unwrap();
    let bytes = std::fs::read(&journal).unwrap();
    for (done, len) in [
        (state.done, state.journal_len - 1),
        (state.done - 1, state.journal_len),
    ] {
        let mut bad = state.clone();
        bad.done = done;
        bad.journal_len = len;
        write_checkpoint(&dir, &bad).unwrap();
        let e = run_batch_file(&scenario, &cfg(&dir, n, 1))
            .unwrap_err()
            .to_string();
        assert!(e.contains("not this journal's state"), "{e}");
        assert_eq!(std::fs::read(&journal).unwrap(), bytes, "nothing cut");
    }
    // Shard 1's state in shard 0's folder: the same counts and, records
    // being the same size, the same length; another last record.
    let shard = |i| {
        let d = root.join(format!("s{i}"));
        run_batch_file(&scenario, &cfg(&d, n, 1).shard(Shard::new(i, 2).unwrap())).unwrap();
        d
    };
    let (s0, s1) = (shard(0), shard(1));
    let (c0, c1) = (
        read_checkpoint(&s0).unwrap().unwrap(),
        read_checkpoint(&s1).unwrap().unwrap(),
    );
    assert_eq!((c0.done, c0.journal_len), (c1.done, c1.journal_len));
    write_checkpoint(&s0, &c1).unwrap();
    let e = run_batch_file(&scenario, &cfg(&s0, n, 1).shard(Shard::new(0, 2).unwrap()))
        .unwrap_err()
        .to_string();
    assert!(e.contains("not this journal's state"), "{e}");
    let e = merge(&[s0, s1], &root.join("m"), Progress::Off, TableFormat::Auto)
        .unwrap_err()
        .to_string();
    assert!(e.contains("not this journal's state"), "{e}");
    let _ = std::fs::remove_dir_all(&root);
}
