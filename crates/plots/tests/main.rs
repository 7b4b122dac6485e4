//! Integration tests: real files rendered into per-test temp directories.

use std::fs;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};

use plots::{
    Band, Color, Figure, Histogram, LineStyle, Panel, PlotError, Scatter, Series, bin_counts,
    decimate, render_figure, render_histogram, split_finite,
};

/// A fresh directory under the system temp dir, removed on drop.
struct TempDir(PathBuf);

impl TempDir {
    fn new(name: &str) -> Self {
        static N: AtomicUsize = AtomicUsize::new(0);
        let dir = std::env::temp_dir().join(format!(
            "plots-test-{}-{}-{name}",
            std::process::id(),
            N.fetch_add(1, Ordering::Relaxed)
        ));
        let _ = fs::remove_dir_all(&dir);
        fs::create_dir_all(&dir).expect("create temp dir");
        Self(dir)
    }
    fn path(&self) -> &Path {
        &self.0
    }
    fn names(&self) -> Vec<String> {
        let mut v: Vec<String> = fs::read_dir(&self.0)
            .expect("read temp dir")
            .map(|e| e.expect("entry").file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        if std::env::var_os("PLOTS_KEEP_TEST_OUTPUT").is_none() {
            let _ = fs::remove_dir_all(&self.0);
        }
    }
}

const PNG_SIGNATURE: [u8; 8] = [0x89, b'P', b'N', b'G', 0x0D, 0x0A, 0x1A, 0x0A];

/// Signature check, then width and height from the IHDR chunk.
fn png_dims(path: &Path) -> (u32, u32) {
    let b = fs::read(path).expect("read png");
    assert_eq!(b[..8], PNG_SIGNATURE, "PNG signature of {}", path.display());
    assert_eq!(&b[12..16], b"IHDR");
    let be = |i: usize| u32::from_be_bytes([b[i], b[i + 1], b[i + 2], b[i + 3]]);
    (be(16), be(20))
}

fn read_svg(path: &Path) -> String {
    let s = fs::read_to_string(path).expect("svg is UTF-8 text");
    assert!(
        s.starts_with("<svg") || s.starts_with("<?xml"),
        "{}",
        &s[..80.min(s.len())]
    );
    assert!(s.trim_end().ends_with("</svg>"));
    s
}

/// The trimmed contents of every `<text>` element.
fn svg_texts(svg: &str) -> Vec<String> {
    svg.split("<text")
        .skip(1)
        .filter_map(|t| {
            let body = &t[t.find('>')? + 1..t.find("</text>")?];
            Some(
                body.trim()
                    .replace("&amp;", "&")
                    .replace("&lt;", "<")
                    .replace("&gt;", ">"),
            )
        })
        .collect()
}

fn linspace(a: f64, b: f64, n: usize) -> Vec<f64> {
    (0..n)
        .map(|i| a + (b - a) * i as f64 / (n.max(2) - 1) as f64)
        .collect()
}

/// A 2x2 figure like the paper's: trajectory (equal aspect), errors with a
/// Monte Carlo band, a scatter of final errors, a long chattering signal.
fn paper_like_figure() -> Figure {
    let t = linspace(0.0, 400.0, 20_001);
    let circle = |r: f64, off: f64| -> (Vec<f64>, Vec<f64>) {
        t.iter()
            .map(|&t| {
                let a = t / 60.0;
                let k = (-t / 30.0).exp() * off;
                (r * a.cos() + k, r * a.sin() - k)
            })
            .unzip()
    };
    let (xd, yd) = circle(100.0, 0.0);
    let (x1, y1) = circle(100.0, 50.0);
    let (x2, y2) = circle(100.0, 30.0);
    let err: Vec<f64> = t.iter().map(|&t| 50.0 * (-t / 40.0).exp()).collect();
    let err2: Vec<f64> = t
        .iter()
        .map(|&t| {
            if t < 20.0 {
                50.0 * (1.0 - t / 20.0).powf(1.5)
            } else {
                0.0
            }
        })
        .collect();
    let lo: Vec<f64> = err.iter().map(|e| e * 0.8).collect();
    let hi: Vec<f64> = err.iter().map(|e| e * 1.2 + 0.5).collect();
    let s_t = linspace(0.0, 100.0, 100_000);
    let s: Vec<f64> = s_t
        .iter()
        .enumerate()
        .map(|(i, &t)| (-t / 10.0).exp() * 5.0 + if i % 2 == 0 { 0.3 } else { -0.3 })
        .collect();
    let fx: Vec<f64> = (0..200)
        .map(|i| ((i * 37) % 101) as f64 / 100.0 - 0.5)
        .collect();
    let fy: Vec<f64> = (0..200)
        .map(|i| ((i * 53) % 97) as f64 / 97.0 - 0.5)
        .collect();

    Figure::new("Airship tracking", 2, 1600, 1200)
        .with_panel(
            Panel::new("x-y plane", "x (m)", "y (m)")
                .equal_aspect()
                .with_series(Series::new("desired", xd, yd).dotted().color(Color::RED))
                .with_series(Series::new("NTSMC", x1, y1).color(Color::BLUE))
                .with_series(
                    Series::new("TS-NTSMC A", x2.clone(), y2.clone())
                        .dash_dot()
                        .color(Color::GREEN),
                )
                .with_series(
                    Series::new("TS-NTSMC B", x2.iter().map(|x| x * 0.98).collect(), y2)
                        .dashed()
                        .color(Color::MAGENTA),
                ),
        )
        .with_panel(
            Panel::new("position error", "t (s)", "e_x (m)")
                .with_band(Band::new("p5-p95", t.clone(), lo, hi))
                .with_series(Series::new("NTSMC median", t.clone(), err).color(Color::BLUE))
                .with_series(Series::new("TS-NTSMC median", t.clone(), err2).dashed()),
        )
        .with_panel(
            Panel::new("final errors", "e_x (m)", "e_y (m)")
                .with_points(Scatter::new("runs", fx, fy).color(Color::GRAY)),
        )
        .with_panel(
            Panel::new("sliding variable", "t (s)", "s_1 (m/s)")
                .x_range(0.0, 70.0)
                .with_series(Series::new("s1", s_t, s)),
        )
}

#[test]
fn renders_2x2_figure_with_lines_band_and_scatter() {
    let dir = TempDir::new("2x2");
    let [svg, png] = render_figure(&paper_like_figure(), &dir.path().join("fig")).unwrap();
    assert_eq!(svg, dir.path().join("fig.svg"));
    assert_eq!(png, dir.path().join("fig.png"));
    let s = read_svg(&svg);
    let texts = svg_texts(&s);
    for text in [
        "Airship tracking",
        "x-y plane",
        "desired",
        "NTSMC",
        "TS-NTSMC A",
        "TS-NTSMC B",
        "p5-p95",
        "runs",
        "s1",
        "x (m)",
        "y (m)",
        "t (s)",
        "e_x (m)",
        "s_1 (m/s)",
    ] {
        assert!(texts.iter().any(|t| t == text), "SVG lacks text {text:?}");
    }
    assert!(s.contains("<polygon"), "band polygon missing");
    assert!(s.contains("<circle"), "scatter markers missing");
    assert_eq!(png_dims(&png), (1600, 1200));
    assert_eq!(dir.names(), ["fig.png", "fig.svg"], "no temporaries left");
    let (svg_kb, png_kb) = (
        fs::metadata(&svg).unwrap().len() / 1024,
        fs::metadata(&png).unwrap().len() / 1024,
    );
    assert!(svg_kb < 2048, "SVG is {svg_kb} KiB");
    eprintln!("2x2 figure: SVG {svg_kb} KiB, PNG {png_kb} KiB");
}

#[test]
fn rerender_replaces_files() {
    let dir = TempDir::new("rerender");
    let stem = dir.path().join("again.v2");
    let fig = Figure::new("", 1, 400, 300).with_panel(Panel::new("a", "x (m)", "y (m)"));
    render_figure(&fig, &stem).unwrap();
    let [svg, _] = render_figure(&fig, &stem).unwrap();
    assert_eq!(svg, dir.path().join("again.v2.svg"));
    assert_eq!(dir.names(), ["again.v2.png", "again.v2.svg"]);
}

#[test]
fn degenerate_series_render_without_error() {
    let dir = TempDir::new("degenerate");
    let nan = f64::NAN;
    let inf = f64::INFINITY;
    let panels = vec![
        Panel::new("flat", "t (s)", "y (m)").with_series(Series::new(
            "flat",
            linspace(0.0, 10.0, 50),
            vec![3.0; 50],
        )),
        Panel::new("zero flat", "t (s)", "y (m)").with_series(Series::new(
            "zeros",
            vec![1.0; 5],
            vec![0.0; 5],
        )),
        Panel::new("empty", "t (s)", "y (m)").with_series(Series::new("none", vec![], vec![])),
        Panel::new("", "", ""),
        Panel::new("nan", "t (s)", "y (m)").with_series(
            Series::new(
                "gappy",
                vec![0.0, 1.0, 2.0, nan, 4.0, 5.0, 6.0, 7.0],
                vec![0.0, nan, 2.0, 3.0, inf, 5.0, -inf, 1e308],
            )
            .dashed(),
        ),
        Panel::new("all nan", "t (s)", "y (m)")
            .with_series(Series::new("nan", vec![nan; 3], vec![nan; 3]))
            .with_band(Band::new(
                "nan band",
                vec![nan; 3],
                vec![nan; 3],
                vec![1.0; 3],
            ))
            .with_points(Scatter::new("nan pts", vec![inf], vec![nan])),
        Panel::new("single", "t (s)", "y (m)")
            .with_series(Series::new("one", vec![2.0], vec![5.0]).dash_dot())
            .with_points(Scatter::new("one pt", vec![2.0], vec![5.0])),
        Panel::new("tiny", "t (s)", "y (m)").with_series(Series::new(
            "tiny",
            vec![1e6, 1e6 + 1e-9],
            vec![1e-300, 2e-300],
        )),
        Panel::new("fixed range", "t (s)", "y (m)")
            .x_range(5.0, 5.0)
            .y_range(2.0, -2.0)
            .equal_aspect()
            .with_series(Series::new(
                "out",
                linspace(-100.0, 100.0, 10),
                linspace(-9.0, 9.0, 10),
            )),
    ];
    let fig = Figure {
        title: "degenerate".into(),
        panels,
        columns: 3,
        width_px: 1500,
        height_px: 1200,
    };
    let [svg, png] = render_figure(&fig, &dir.path().join("degenerate")).unwrap();
    read_svg(&svg);
    assert_eq!(png_dims(&png), (1500, 1200));

    // No panels at all, and zero columns.
    let empty = Figure {
        columns: 0,
        ..Figure::default()
    };
    render_figure(&empty, &dir.path().join("blank")).unwrap();
    let one = Figure {
        columns: 0,
        ..Figure::default()
    }
    .with_panel(Panel::new("p", "x", "y"));
    render_figure(&one, &dir.path().join("zero-columns")).unwrap();
}

#[test]
fn bad_input_is_an_error_not_a_panic() {
    let dir = TempDir::new("bad-input");
    let stem = dir.path().join("bad");
    let mismatch = Figure::default().with_panel(
        Panel::new("p", "x", "y").with_series(Series::new("short", vec![1.0, 2.0], vec![1.0])),
    );
    let e = render_figure(&mismatch, &stem).unwrap_err();
    assert!(matches!(e, PlotError::InvalidInput { .. }), "{e}");
    assert!(e.to_string().contains("short"), "{e}");

    let band = Figure::default().with_panel(Panel::new("p", "x", "y").with_band(Band::new(
        "b",
        vec![1.0],
        vec![],
        vec![2.0],
    )));
    assert!(matches!(
        render_figure(&band, &stem),
        Err(PlotError::InvalidInput { .. })
    ));

    let range = Figure::default().with_panel(Panel::new("p", "x", "y").y_range(0.0, f64::NAN));
    assert!(matches!(
        render_figure(&range, &stem),
        Err(PlotError::InvalidInput { .. })
    ));

    for (w, h) in [(0, 600), (800, 10), (100_000, 100_000)] {
        let fig = Figure::new("", 1, w, h);
        assert!(matches!(
            render_figure(&fig, &stem),
            Err(PlotError::InvalidInput { .. })
        ));
    }
    let crowded = Figure {
        panels: vec![Panel::new("p", "x (m)", "y (m)"); 64],
        columns: 8,
        width_px: 400,
        height_px: 300,
        ..Figure::default()
    };
    assert!(matches!(
        render_figure(&crowded, &stem),
        Err(PlotError::InvalidInput { .. })
    ));

    let h = Histogram::new("h", "x", "n", 0).with_group("a", vec![1.0]);
    assert!(matches!(
        render_histogram(&h, &stem),
        Err(PlotError::InvalidInput { .. })
    ));
    let h = Histogram::new("h", "x", "n", 5).range(f64::INFINITY, 1.0);
    assert!(matches!(
        render_histogram(&h, &stem),
        Err(PlotError::InvalidInput { .. })
    ));

    let e = render_figure(&Figure::default(), Path::new("/")).unwrap_err();
    assert!(matches!(e, PlotError::InvalidInput { .. }), "{e}");

    assert!(dir.names().is_empty(), "left behind: {:?}", dir.names());
}

#[test]
fn histogram_with_two_groups() {
    let dir = TempDir::new("hist");
    let bins = 12;
    // Every bin non-empty for both groups.
    let a: Vec<f64> = (0..600).map(|i| (i % 120) as f64 / 10.0).collect();
    let b: Vec<f64> = (0..300).map(|i| 0.05 + (i % 240) as f64 / 20.0).collect();
    let h = Histogram::new("final error", "|e| (m)", "runs", bins)
        .with_group("NTSMC", a.clone())
        .with_group("TS-NTSMC", b.clone())
        .range(0.0, 12.0);
    let [svg, png] = render_histogram(&h, &dir.path().join("hist")).unwrap();
    let s = read_svg(&svg);
    let texts = svg_texts(&s);
    for t in ["NTSMC", "TS-NTSMC", "|e| (m)", "runs", "final error"] {
        assert!(texts.iter().any(|x| x == t), "SVG lacks {t:?}");
    }
    assert_eq!(png_dims(&png), plots::HISTOGRAM_SIZE_PX);

    // Filled bars per group colour: `bins` bars plus one legend swatch.
    for (i, values) in [a, b].iter().enumerate() {
        let c = Color::palette(i);
        let fill = format!("fill=\"#{:02X}{:02X}{:02X}\"", c.0, c.1, c.2);
        let n = s
            .lines()
            .filter(|l| l.starts_with("<rect") && l.contains(&fill))
            .count();
        assert_eq!(n, bins + 1, "group {i}");
        let counts = bin_counts(values, bins, (0.0, 12.0));
        assert_eq!(counts.len(), bins);
        assert!(counts.iter().all(|&n| n > 0));
        assert_eq!(counts.iter().sum::<u64>(), values.len() as u64);
    }

    // Auto range, NaN values, an empty group.
    let h = Histogram::new("auto", "x (m)", "runs", 7)
        .with_group("a", vec![1.0, f64::NAN, 2.0, 2.0, 3.0])
        .with_group("empty", vec![]);
    render_histogram(&h, &dir.path().join("auto")).unwrap();
    let flat = Histogram::new("flat", "x (m)", "runs", 3).with_group("a", vec![4.0; 10]);
    render_histogram(&flat, &dir.path().join("flat")).unwrap();
    let none = Histogram::new("none", "x (m)", "runs", 3);
    render_histogram(&none, &dir.path().join("none")).unwrap();
}

#[test]
fn bin_counts_edges() {
    assert_eq!(
        bin_counts(&[0.0, 1.0, 2.0, 3.0, 4.0], 4, (0.0, 4.0)),
        [1, 1, 1, 2]
    );
    assert_eq!(bin_counts(&[-1.0, 5.0, f64::NAN], 2, (0.0, 4.0)), [0, 0]);
    assert!(bin_counts(&[1.0], 0, (0.0, 1.0)).is_empty());
}

#[test]
fn missing_directory_is_an_error_naming_it_and_leaves_nothing() {
    let dir = TempDir::new("atomic");
    let missing = dir.path().join("no-such-dir");
    let e = render_figure(&paper_like_figure(), &missing.join("fig")).unwrap_err();
    assert!(matches!(e, PlotError::OutputDir { .. }), "{e}");
    assert!(e.to_string().contains("no-such-dir"), "{e}");
    assert!(!missing.exists());
    assert!(dir.names().is_empty());

    let h = Histogram::new("h", "x", "n", 3).with_group("a", vec![1.0]);
    let e = render_histogram(&h, &missing.join("h")).unwrap_err();
    assert!(e.to_string().contains("no-such-dir"), "{e}");

    // A file where the directory should be.
    fs::write(dir.path().join("file"), b"x").unwrap();
    let e = render_figure(&Figure::default(), &dir.path().join("file").join("fig")).unwrap_err();
    assert!(matches!(e, PlotError::OutputDir { .. }), "{e}");
    assert_eq!(dir.names(), ["file"]);
}

#[test]
fn no_temporaries_after_success() {
    let dir = TempDir::new("tmp-clean");
    let fig = Figure::new("t", 2, 800, 400)
        .with_panel(Panel::new("a", "x (m)", "y (m)").with_series(Series::new(
            "s",
            vec![0.0, 1.0],
            vec![0.0, 1.0],
        )))
        .with_panel(Panel::new("b", "x (m)", "y (m)"));
    for i in 0..3 {
        render_figure(&fig, &dir.path().join(format!("f{i}"))).unwrap();
    }
    let names = dir.names();
    assert_eq!(names.len(), 6);
    assert!(
        names
            .iter()
            .all(|n| !n.contains("tmp") && !n.starts_with('.')),
        "{names:?}"
    );
}

#[test]
fn long_series_svg_stays_small() {
    let dir = TempDir::new("long");
    let n = 100_000;
    let t = linspace(0.0, 500.0, n);
    // Chattering (worst case for dashes), smooth, and noisy.
    let chatter: Vec<f64> = (0..n)
        .map(|i| if i % 2 == 0 { 1.0 } else { -1.0 })
        .collect();
    let smooth: Vec<f64> = t.iter().map(|t| (t / 30.0).sin()).collect();
    let noisy: Vec<f64> = (0..n)
        .map(|i| ((i as f64 * 12.9898).sin() * 43_758.545).fract() * 0.5)
        .collect();
    let fig = Figure::new("long", 1, 1200, 700).with_panel(
        Panel::new("three long series", "t (s)", "s (1)")
            .with_series(Series::new("chatter", t.clone(), chatter).dashed())
            .with_series(Series::new("smooth", t.clone(), smooth).dash_dot())
            .with_series(Series::new("noisy", t, noisy)),
    );
    let [svg, png] = render_figure(&fig, &dir.path().join("long")).unwrap();
    let size = fs::metadata(&svg).unwrap().len();
    assert!(size < 2 * 1024 * 1024, "SVG is {size} bytes");
    assert_eq!(png_dims(&png), (1200, 700));
    eprintln!(
        "3 x 1e5 points: SVG {} KiB, PNG {} KiB",
        size / 1024,
        fs::metadata(&png).unwrap().len() / 1024
    );
}

#[test]
fn equal_aspect_draws_a_square_as_a_square() {
    let dir = TempDir::new("aspect");
    let sq_x = vec![0.0, 10.0, 10.0, 0.0, 0.0];
    let sq_y = vec![0.0, 0.0, 10.0, 10.0, 0.0];
    for (w, h) in [(900, 400), (400, 900)] {
        let fig = Figure::new("", 1, w, h).with_panel(
            Panel::new("square", "x (m)", "y (m)")
                .equal_aspect()
                .with_series(Series::new("", sq_x.clone(), sq_y.clone()).color(Color::RED)),
        );
        let [svg, _] = render_figure(&fig, &dir.path().join(format!("sq{w}"))).unwrap();
        let s = read_svg(&svg);
        let line = s
            .lines()
            .find(|l| l.starts_with("<polyline") && l.contains("stroke=\"#DC1414\""))
            .expect("square polyline");
        let pts = line
            .split("points=\"")
            .nth(1)
            .unwrap()
            .split('"')
            .next()
            .unwrap();
        let xy: Vec<(f64, f64)> = pts
            .split_whitespace()
            .map(|p| {
                let (a, b) = p.split_once(',').unwrap();
                (a.parse().unwrap(), b.parse().unwrap())
            })
            .collect();
        assert_eq!(xy.len(), 5, "{pts}");
        let span = |f: fn(&(f64, f64)) -> f64| {
            let v: Vec<f64> = xy.iter().map(f).collect();
            v.iter().copied().fold(f64::NEG_INFINITY, f64::max)
                - v.iter().copied().fold(f64::INFINITY, f64::min)
        };
        let (pw, ph) = (span(|p| p.0), span(|p| p.1));
        assert!(
            (pw - ph).abs() <= 1.0,
            "{w}x{h}: square drawn {pw} x {ph} px"
        );
    }
}

#[test]
fn labels_with_markup_characters_stay_well_formed() {
    let dir = TempDir::new("escape");
    let label = "η_d & <ψ> \"quoted\"";
    let fig = Figure::new("a & b", 1, 600, 400).with_panel(
        Panel::new("<title>", "ψ (rad)", "r & s (m/s)").with_series(Series::new(
            label,
            vec![0.0, 1.0],
            vec![1.0, 0.0],
        )),
    );
    let [svg, png] = render_figure(&fig, &dir.path().join("esc")).unwrap();
    let s = read_svg(&svg);
    assert!(
        !s.contains("<ψ>") && !s.contains("<title>"),
        "raw markup leaked"
    );
    let texts = svg_texts(&s);
    for t in ["a & b", "<title>", "ψ (rad)", "r & s (m/s)"] {
        assert!(texts.iter().any(|x| x == t), "missing {t:?} in {texts:?}");
    }
    assert!(
        texts.iter().any(|x| x.starts_with("η_d & <ψ>")),
        "{texts:?}"
    );
    assert_eq!(png_dims(&png), (600, 400));
}

#[test]
fn decimation_keeps_global_extremes() {
    let n = 100_000;
    let x: Vec<f64> = (0..n).map(|i| i as f64 * 0.01).collect();
    let mut y: Vec<f64> = x
        .iter()
        .map(|t| (t * 3.0).sin() + 0.1 * (t * 97.0).cos())
        .collect();
    y[12_345] = 42.0; // a lone spike
    y[77_777] = -17.0; // a lone dip
    let pts: Vec<(f64, f64)> = x.iter().copied().zip(y.iter().copied()).collect();
    let d = decimate(&pts, (0.0, 1000.0), (-20.0, 45.0), 800, 500);
    assert!(d.len() <= 4 * 801, "{} points kept", d.len());
    assert!(d.contains(&(x[12_345], 42.0)));
    assert!(d.contains(&(x[77_777], -17.0)));
    let max = d.iter().map(|p| p.1).fold(f64::NEG_INFINITY, f64::max);
    let min = d.iter().map(|p| p.1).fold(f64::INFINITY, f64::min);
    assert_eq!((min, max), (-17.0, 42.0));
    assert_eq!(d.first(), pts.first());
    assert_eq!(d.last(), pts.last());
    // Order is preserved (x increasing here).
    assert!(d.windows(2).all(|w| w[0].0 <= w[1].0));

    // A trajectory (x not monotonic) keeps its x and y extremes too.
    let traj: Vec<(f64, f64)> = (0..n)
        .map(|i| {
            let a = i as f64 * 1e-4; // about 1.6 turns
            (100.0 * a.cos(), 60.0 * (2.0 * a).sin())
        })
        .collect();
    let d = decimate(&traj, (-110.0, 110.0), (-70.0, 70.0), 600, 400);
    assert!(d.len() < n / 10, "{}", d.len());
    let ext = |f: fn(&(f64, f64)) -> f64, pts: &[(f64, f64)]| {
        pts.iter()
            .map(f)
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
                (a.min(v), b.max(v))
            })
    };
    assert_eq!(ext(|p| p.0, &d), ext(|p| p.0, &traj));
    assert_eq!(ext(|p| p.1, &d), ext(|p| p.1, &traj));
}

#[test]
fn split_finite_makes_gaps() {
    let s = split_finite(&[0.0, 1.0, f64::NAN, 3.0], &[0.0, 1.0, 2.0, 3.0]);
    assert_eq!(s, vec![vec![(0.0, 0.0), (1.0, 1.0)], vec![(3.0, 3.0)]]);
}

#[test]
fn line_style_default_is_solid() {
    assert_eq!(LineStyle::default(), LineStyle::Solid);
    assert_eq!(
        Series::new("a", vec![], vec![]).dashed().style,
        LineStyle::Dashed
    );
}

mod properties {
    use super::*;
    use proptest::prelude::*;

    fn value() -> impl Strategy<Value = f64> {
        prop_oneof![
            8 => -1e3..1e3_f64,
            1 => Just(f64::NAN),
            1 => Just(f64::INFINITY),
            1 => Just(f64::NEG_INFINITY),
            1 => Just(0.0),
            1 => Just(1e300),
            1 => prop::num::f64::ANY,
        ]
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]

        #[test]
        fn decimate_keeps_extremes(ys in prop::collection::vec(-1e6..1e6_f64, 1..3000), w in 1_u32..400) {
            let pts: Vec<(f64, f64)> = ys.iter().enumerate().map(|(i, &y)| (i as f64, y)).collect();
            let d = decimate(&pts, (0.0, ys.len() as f64), (-1e6, 1e6), w, 300);
            let max = |v: &[(f64, f64)]| v.iter().map(|p| p.1).fold(f64::NEG_INFINITY, f64::max);
            let min = |v: &[(f64, f64)]| v.iter().map(|p| p.1).fold(f64::INFINITY, f64::min);
            prop_assert_eq!(max(&d), max(&pts));
            prop_assert_eq!(min(&d), min(&pts));
            prop_assert_eq!(d.first(), pts.first());
            prop_assert_eq!(d.last(), pts.last());
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(12))]

        #[test]
        fn any_data_renders_or_errors_cleanly(
            xs in prop::collection::vec(value(), 0..40),
            ys in prop::collection::vec(value(), 0..40),
            equal in any::<bool>(),
            style in 0_usize..4,
        ) {
            let n = xs.len().min(ys.len());
            let style = [LineStyle::Solid, LineStyle::Dashed, LineStyle::Dotted, LineStyle::DashDot][style];
            let mut panel = Panel::new("p", "x (m)", "y (m)")
                .with_series(Series::new("s", xs[..n].to_vec(), ys[..n].to_vec()).style(style))
                .with_points(Scatter::new("pts", ys[..n].to_vec(), xs[..n].to_vec()))
                .with_band(Band::new("b", xs[..n].to_vec(), ys[..n].to_vec(), xs[..n].to_vec()));
            panel.equal_aspect = equal;
            let fig = Figure::new("", 1, 320, 240).with_panel(panel);
            let dir = TempDir::new("prop");
            let r = render_figure(&fig, &dir.path().join("p"));
            prop_assert!(r.is_ok(), "{:?}", r.err());
            prop_assert_eq!(dir.names(), vec!["p.png".to_string(), "p.svg".to_string()]);
        }
    }
}
