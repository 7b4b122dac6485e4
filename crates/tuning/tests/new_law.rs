//! A law added in one file and one line: `controllers/src/pd.rs` (its
//! parameters, its law, its lane form, its gains) and the `Pd(PdParams)`
//! line of `controllers/src/laws.rs`. No other crate names it, yet it is
//! read from a scenario file, flown, flown in lock-step batches with the
//! bits of its single runs, and tuned by the gains it declares.

use std::path::Path;

use closed_loop::{Isa, Outcome};
use controllers::ControllerConfig;
use sim_runner::Scenario;
use tuning::{Optimiser, TuneConfig, TuneError, TuneSpec, tune};

/// The paper's scenario (its airship, start, reference, disturbance and
/// dispersion) over 60 s, flown by the PD with feed-forward, as a user
/// writes it.
fn pd_scenario() -> Scenario {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let paper = std::fs::read_to_string(root.join("scenarios/paper.ron")).unwrap();
    let cut = paper.find("    controllers: [").unwrap();
    let text = format!(
        "{}    controllers: [
        (
            label: \"pd\",
            display: \"PD with feed-forward\",
            law: Pd(kp: (0.25, 0.25, 0.25, 4.0, 4.0, 4.0), kd: (1.0, 1.0, 1.0, 4.0, 4.0, 4.0)),
        ),
    ],
)
",
        paper[..cut].replace("t_end_s: 400.0", "t_end_s: 60.0")
    );
    Scenario::from_ron(&text, Path::new("pd.ron")).unwrap()
}

#[test]
fn a_law_in_one_file_is_read_flown_batched_and_tuned() {
    let s = pd_scenario();
    let ControllerConfig::Pd(params) = s.controllers[0].law else {
        panic!("{:?}", s.controllers[0].law)
    };
    assert_eq!(s.controllers[0].law.kind(), "Pd");
    // Its bad gains are named at their field, like any law's.
    let mut bad = s.clone();
    if let ControllerConfig::Pd(p) = &mut bad.controllers[0].law {
        p.kd[4] = 0.0;
    }
    let e = bad.prepare().unwrap_err();
    assert_eq!(e.field(), Some("controllers[0].law.kd[4]"), "{e}");

    // Flown: from 70 m off, the critically damped position loop (2 s time
    // constant) brings the error down to the offset the lateral disturbance
    // leaves, |d| / ((m + m_v) kp): 9 mm at 60 s, where d = -0.06 N.
    let p = s.prepare().unwrap();
    let run = &sim_runner::run_all(&s, &p, false)[0];
    assert_eq!(run.summary.outcome, Outcome::Completed, "{run:?}");
    let e_end = run.summary.metrics.final_position_error_m;
    assert!(e_end > 1e-3 && e_end < 0.02, "final error {e_end} m");

    // Batched: six perturbed airships in lock-step (a group of four and a
    // padded group of two on AVX2) give the bits each flies alone.
    let ks: Vec<u64> = (0..6).collect();
    let together = montecarlo::run_samples(&s, &p, 9, &ks, Isa::detect()).unwrap();
    let alone = montecarlo::run_samples(&s, &p, 9, &ks, Isa::baseline()).unwrap();
    assert_eq!(format!("{together:?}"), format!("{alone:?}"));
    assert!(together.iter().all(|r| r.runs[0].outcome == "completed"));
    assert_ne!(
        together[0].runs[0].metrics.iae,
        together[1].runs[0].metrics.iae
    );

    // Tuned: by the gains the law declares, on 3 airships.
    let spec = TuneSpec {
        controller: "pd".into(),
        params: vec![
            "kp_pos=0.05:1:log".parse().unwrap(),
            "kd_pos=0.3:3".parse().unwrap(),
        ],
        objective: "p50:iae".parse().unwrap(),
        max_diverged: None,
        min_converged_by_t_s: None,
        limits: vec![],
        optimiser: Optimiser::NelderMead,
        samples: 3,
        seed: 1,
        holdout_samples: 3,
        holdout_seed: 2,
        max_evals: 6,
    };
    let dir = std::env::temp_dir().join(format!("tuning-new-law-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let cfg = TuneConfig {
        spec: spec.clone(),
        jobs: Some(2),
        out: dir.clone(),
        stop_after: None,
        progress: false,
        t_end_s: Some(20.0),
    };
    let tuned = tune(&s, &cfg).unwrap();
    assert_eq!(tuned.computed, 6);
    let best = &tuned.report.candidates[tuned.report.best.expect("a best candidate")];
    let text = std::fs::read_to_string(dir.join("tuned.ron")).unwrap();
    let back = Scenario::from_ron(&text, &dir.join("tuned.ron")).unwrap();
    let ControllerConfig::Pd(t) = back.controllers[0].law else {
        panic!("the PD")
    };
    assert_eq!(t.kp[..3], [best.params["kp_pos"]; 3]);
    assert_eq!(t.kd[..3], [best.params["kd_pos"]; 3]);
    // The attitude gains, not tuned, are the scenario's.
    assert_eq!((&t.kp[3..], &t.kd[3..]), (&params.kp[3..], &params.kd[3..]));
    // A gain the law does not declare is refused with the ones it does.
    let unknown = TuneConfig {
        spec: TuneSpec {
            params: vec!["kappa=1:2".parse().unwrap()],
            ..spec
        },
        out: dir.join("unknown"),
        ..cfg
    };
    match tune(&s, &unknown) {
        Err(TuneError::InvalidArgument { arg, reason, .. }) => {
            assert_eq!(arg, "--param");
            assert!(
                reason.contains("Pd has no such gain; it has kp_pos, kp_att, kd_pos, kd_att"),
                "{reason}"
            );
        }
        other => panic!("{other:?}"),
    }
    let _ = std::fs::remove_dir_all(&dir);
}
