//! The RGBlimp's published model, as the toolkit writes it
//! (scenarios/rgblimp.ron), against the authors' own: their accelerations
//! at every logged state of the shipped flights, and the drift of their
//! model on the test flights as the data's README measured it.

use std::path::{Path, PathBuf};

use airship_model::{Kinematics, Plant, State};
use identification::{DriftConfig, Model, Validation, rgblimp, validate};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn flight(n: u32) -> PathBuf {
    root().join(format!("data/rgblimp/data_{n}.csv.gz"))
}

/// The authors' split: per thrust pair, flights 1-3 fit and 4 tests.
const TEST_FLIGHTS: [u32; 7] = [4, 24, 44, 64, 84, 104, 124];

#[test]
fn the_toolkit_model_gives_the_authors_accelerations() {
    let model = Model::from_scenario(&root().join("scenarios/rgblimp.ron")).unwrap();
    let (mut worst, mut sum_sq) = (0.0f64, 0.0);
    let mut rows = 0;
    for n in TEST_FLIGHTS {
        let f = rgblimp::read(&flight(n)).unwrap();
        assert_eq!(f.gondola_m, [0.0747, 0.0006, 0.238]);
        let tau = model.wrenches(&f.log).unwrap();
        let nu = f.log.nu.as_ref().unwrap();
        for k in 0..f.log.len() {
            let s = State {
                eta: f.log.eta[k],
                nu: nu[k],
            };
            let kin = Kinematics::new(&s.eta).unwrap();
            let d = model.airship().derivative(&s, &kin, &tau[k]);
            for i in 0..6 {
                let e = d.nu[i] - f.model_acceleration[k][i];
                worst = worst.max(e.abs());
                sum_sq += e * e;
            }
            rows += 1;
        }
    }
    let rms = (sum_sq / (6 * rows) as f64).sqrt();
    eprintln!("{rows} rows, worst acceleration difference {worst:e}, rms {rms:e}");
    assert_eq!(rows, 19_047);
    // A line-by-line port of RGBlimp_dynamics.py in plain Python gives the
    // toolkit's numbers to 1e-11 at the worst row (flight 84, row 228, pitch
    // at 0.85 m/s); the files' columns differ from both by up to 8.4e-5
    // (m/s², rad/s²; rms 1.3e-5), as much as parameters.py's rounding to
    // four decimals moves them (half a unit of Cmy0 alone is 3e-4 rad/s²
    // of pitch at that speed).
    assert!(worst < 1e-4, "worst {worst:e}");
    assert!(rms < 2e-5, "rms {rms:e}");
}

#[test]
fn the_published_model_drifts_as_the_readme_measured() {
    let model = Model::from_scenario(&root().join("scenarios/rgblimp.ron")).unwrap();
    let flights = TEST_FLIGHTS
        .iter()
        .map(|&n| rgblimp::read(&flight(n)).unwrap().log)
        .collect();
    let out = validate(&Validation {
        models: vec![model],
        flights,
        config: DriftConfig::default(),
    })
    .unwrap();
    let s = &out[0].summary;
    // data/rgblimp/README.md: 0.96 m on average, 1.82 m at the end; 0.05,
    // 0.41 and 0.61 m at 1, 5 and 10 s after the start.
    let close = |got: f64, want: f64| (got - want).abs() < 0.005;
    assert!(close(s.mean_position_m, 0.96), "{s:#?}");
    assert!(close(s.final_position_m, 1.82), "{s:#?}");
    // The straight glide data_124 lasts less than 10 s.
    for ((at, want), count) in s.at.iter().zip([0.05, 0.41, 0.61]).zip([7, 7, 6]) {
        assert_eq!(at.count, count);
        assert!(close(at.position_m.unwrap(), want), "{s:#?}");
    }
    assert!(
        out[0]
            .flights
            .iter()
            .all(|f| f.stopped.is_none() && f.segments == 1)
    );
}

#[test]
fn every_shipped_flight_reads() {
    let mut n = 0;
    let mut rows = 0;
    for pair in [0, 20, 40, 60, 80, 100, 120] {
        for k in 1..=4 {
            let f = rgblimp::read(&flight(pair + k)).unwrap();
            assert_eq!(f.gondola_m, rgblimp::DEFAULT_GONDOLA_M);
            assert!(f.log.constants.is_empty(), "{:?}", f.log.constants);
            assert_eq!(f.log.name, format!("data_{}", pair + k));
            assert_eq!(f.log.segments, vec![0..f.log.len()]);
            rows += f.log.len();
            n += 1;
        }
    }
    assert_eq!(n, 28);
    assert!(rows > 50_000, "{rows}");
}

#[test]
fn a_truncated_rgblimp_file_is_refused_not_a_panic() {
    let text = rgblimp_header();
    let dir = std::env::temp_dir().join(format!("rgblimp-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join("data_0.csv");
    std::fs::write(&p, &text).unwrap();
    let e = rgblimp::read(&p).unwrap_err().to_string();
    assert!(e.contains("data_0.csv") && e.contains("0 rows"), "{e}");
    // And read_any tells it by its header.
    let e = rgblimp::read_any(&p).unwrap_err().to_string();
    assert!(e.contains("0 rows"), "{e}");
}

/// At its default place the gondola gives exactly the airship and the
/// propellers `scenarios/rgblimp.ron` writes (its comments derive them by
/// hand from `parameters.py`).
#[test]
fn the_gondola_constants_at_the_default_place_are_the_scenario() {
    let model = Model::from_scenario(&root().join("scenarios/rgblimp.ron")).unwrap();
    let p = model.airship().params();
    let text = std::fs::read_to_string(root().join("scenarios/rgblimp.ron")).unwrap();
    for (name, value) in rgblimp::gondola_constants(rgblimp::DEFAULT_GONDOLA_M) {
        let written = match name.as_str() {
            "thrusters.left.position_m[2]" | "thrusters.right.position_m[2]" => {
                assert!(text.contains(&format!("0.15, {value})")), "{name} {value}");
                continue;
            }
            n => identification::fit_params::named(n, p).unwrap().get(p),
        };
        assert!(
            (written - value).abs() <= 1e-12 * value.abs().max(1e-3),
            "{name}: the scenario has {written}, the gondola gives {value}"
        );
    }
}

/// A flight with the gondola moved (rb_x 2 cm forward, rewritten in a
/// shipped file) carries its gondola's constants, replays on them, and
/// refuses a fit of what they fix, at the log's gondola column; a
/// constants file beside it may not set them again.
#[test]
fn a_moved_gondola_gives_its_flight_constants() {
    use std::io::Read;
    let bytes = std::fs::read(flight(24)).unwrap();
    let mut text = String::new();
    flate2::read::GzDecoder::new(&bytes[..])
        .read_to_string(&mut text)
        .unwrap();
    let mut lines = text.lines();
    let header = lines.next().unwrap();
    let col = header.split(',').position(|h| h == "rb_series_1").unwrap();
    let mut out = format!("{header}\n");
    for line in lines {
        let mut f: Vec<String> = line.split(',').map(str::to_string).collect();
        f[col] = "0.0947".into();
        out.push_str(&f.join(","));
        out.push('\n');
    }
    let dir = std::env::temp_dir().join(format!("rgblimp-gondola-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join("data_924.csv");
    std::fs::write(&p, &out).unwrap();
    let _ = std::fs::remove_file(identification::flight_log::constants_path(&p));
    let moved = rgblimp::read_any(&p).unwrap();
    let expect = rgblimp::gondola_constants([0.0947, 0.0006, 0.238]);
    let got: Vec<(String, f64)> = moved
        .constants
        .iter()
        .map(|c| (c.name.clone(), c.value))
        .collect();
    assert_eq!(got, expect);
    assert!(
        moved
            .constants
            .iter()
            .all(|c| c.row == 2 && c.column == "rb_series_1")
    );
    let model = Model::from_scenario(&root().join("scenarios/rgblimp.ron")).unwrap();
    let (m, airship) = model.for_log(&moved).unwrap();
    assert_eq!(airship.len(), 9);
    let x_g = m.airship().params().x_g_m;
    assert!(x_g > model.airship().params().x_g_m + 0.006, "{x_g}");
    // Replayed on its own gondola, not the default one.
    let drift = |flights| {
        validate(&Validation {
            models: vec![model.clone()],
            flights,
            config: DriftConfig::default(),
        })
        .unwrap()[0]
            .summary
            .mean_position_m
    };
    let mut plain = moved.clone();
    plain.constants.clear();
    assert_ne!(drift(vec![moved.clone()]), drift(vec![plain]));
    // What the gondola fixes cannot be fitted on this flight.
    let scenario = sim_runner::Scenario::load(&root().join("scenarios/rgblimp.ron")).unwrap();
    let mut cfg = identification::IdentifyConfig::new(vec!["cg".into()]);
    cfg.output_error = None;
    let e = identification::identify(
        &scenario,
        &root().join("scenarios/rgblimp.ron"),
        &[moved],
        &[],
        &cfg,
    )
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("data_924.csv, row 2, column `rb_series_1`") && e.contains("x_g_m"),
        "{e}"
    );
    // Nor be given again beside it.
    std::fs::write(
        identification::flight_log::constants_path(&p),
        "name,value\nm_kg,0.16\nz_g_m,0.09\n",
    )
    .unwrap();
    let e = rgblimp::read_any(&p).unwrap_err().to_string();
    assert!(
        e.contains("data_924.constants.csv, row 3") && e.contains("gondola"),
        "{e}"
    );
}

/// The header line of an RGBlimp file.
fn rgblimp_header() -> String {
    use std::io::Read;
    let bytes = std::fs::read(flight(4)).unwrap();
    let mut text = String::new();
    flate2::read::GzDecoder::new(&bytes[..])
        .read_to_string(&mut text)
        .unwrap();
    format!("{}\n", text.lines().next().unwrap())
}

/// A small identification on one thrust pair (flights 21-23 fit, 24
/// tests), pinned: the buoyancy, the drag and lift at zero incidence and
/// the yaw rate moment, by equation error then 3 s output-error windows.
/// The fit lowers the held-out drift of the published model and its
/// numbers do not move unnoticed.
#[test]
fn a_small_rgblimp_identification_is_pinned() {
    use identification::output_error::OutputErrorConfig;
    use identification::{IdentifyConfig, identify};
    let path = root().join("scenarios/rgblimp.ron");
    let base = sim_runner::Scenario::load(&path).unwrap();
    let read = |n: u32| rgblimp::read(&flight(n)).unwrap().log;
    let train = [read(21), read(22), read(23)];
    let test = [read(24)];
    let mut cfg = IdentifyConfig::new(vec![
        "buoyancy_ratio=0.9..1.0,aero.drag[0],aero.lift[0],aero.rate_moment_n_m_s[2]".into(),
    ]);
    cfg.output_error = Some(OutputErrorConfig {
        stages_s: vec![3.0],
        max_iterations: 6,
        ..OutputErrorConfig::default()
    });
    let id = identify(&base, &path, &train, &test, &cfg).unwrap();
    let got: Vec<(String, f64, Option<f64>)> = id
        .parameters
        .iter()
        .map(|p| (p.name.clone(), p.value, p.std))
        .collect();
    eprintln!("{got:?}");
    // The lift at zero incidence is poorly determined: its interval holds
    // zero, and it keeps its estimate.
    let pinned = [
        (0.9582829144876159, Some(0.003846156331649375)),
        (0.28196092817551155, Some(0.03996636908590881)),
        (0.10442382833840867, Some(0.15421000676189425)),
        (-0.014282562550464692, Some(0.00017732384645534612)),
    ];
    for ((name, value, std), (want_v, want_s)) in got.iter().zip(pinned) {
        assert!(
            (value - want_v).abs() <= 1e-9 * want_v.abs(),
            "{name}: {value} vs {want_v}"
        );
        match (std, want_s) {
            (Some(s), Some(w)) => assert!((s - w).abs() <= 1e-6 * w, "{name}: std {s} vs {w}"),
            (None, None) => {}
            other => panic!("{name}: {other:?}"),
        }
    }
    // The lift at zero incidence: determined, but not its sign.
    let lift = &id.parameters[2];
    assert!(
        lift.undetermined.is_none() && lift.poorly_determined,
        "{lift:?}"
    );
    let (published, identified) = (&id.validation[0].summary, &id.validation[1].summary);
    eprintln!("{published:?}\n{identified:?}");
    assert!(identified.prediction[0].position_m < published.prediction[0].position_m);
    assert!(identified.mean_position_m < published.mean_position_m);
    assert!(
        (identified.mean_position_m - 0.798164956744073).abs() < 1e-9,
        "{identified:?}"
    );
    // identified.ron carries the Gaussian dispersion of the buoyancy ratio.
    let d = id
        .dispersion
        .as_ref()
        .expect("buoyancy_ratio is dispersible");
    assert_eq!(d.params, [airship_model::ParamId::BuoyancyRatio]);
    assert_eq!(
        id.not_dispersed,
        ["aero.drag[0]", "aero.lift[0]", "aero.rate_moment_n_m_s[2]"]
    );
}
