//! Feasibility verified by simulation (SPEC 9.3): the Clopper-Pearson
//! interval against closed forms and its symmetry, and `verify` on the
//! shipped actuated scenario (shortened): the a-priori answer confirmed,
//! the same bytes whatever `--jobs` and after a resume, bad input refused.

use std::path::Path;

use feasibility::{
    FeasibilityError, FeasibilityOptions, Verification, VerifyOptions, feasibility,
    write_verification,
};
use montecarlo::{BatchConfig, clopper_pearson};
use proptest::prelude::*;
use sim_runner::Scenario;

use crate::{cfg, temp_dir};

/// [`feasibility::verify`], and its files written as `cargo xtask verify`
/// writes them.
fn verify(
    s: &Scenario,
    opts: &VerifyOptions,
    cfg: &BatchConfig,
    a_priori: Option<&feasibility::Feasibility>,
) -> Result<Verification, FeasibilityError> {
    let v = feasibility::verify(s, opts, cfg, a_priori)?;
    write_verification(&cfg.out, &v, a_priori)?;
    Ok(v)
}

#[test]
fn clopper_pearson_matches_closed_forms() {
    // k = 0 and k = n have closed forms: (a/2)^(1/n).
    for n in [1u64, 10, 32, 100, 1000] {
        let edge = 0.025f64.powf(1.0 / n as f64);
        let (lo, hi) = clopper_pearson(0, n, 0.95);
        assert_eq!(lo, 0.0);
        assert!((hi - (1.0 - edge)).abs() < 1e-9, "n = {n}: {hi}");
        let (lo, hi) = clopper_pearson(n, n, 0.95);
        assert_eq!(hi, 1.0);
        assert!((lo - edge).abs() < 1e-9, "n = {n}: {lo}");
    }
    // A textbook value: 5 of 10 gives [0.1871, 0.8129].
    let (lo, hi) = clopper_pearson(5, 10, 0.95);
    assert!(
        (lo - 0.187_086).abs() < 1e-5 && (hi - 0.812_914).abs() < 1e-5,
        "{lo} {hi}"
    );
    // And 88 of 100, the verified scenario's t_s = 12 s: [0.800, 0.936].
    let (lo, hi) = clopper_pearson(88, 100, 0.95);
    assert!(
        (lo - 0.7998).abs() < 1e-3 && (hi - 0.9364).abs() < 1e-3,
        "{lo} {hi}"
    );
    assert_eq!(clopper_pearson(0, 0, 0.95), (0.0, 1.0));
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]

    /// Successes and failures swap the interval's ends, it holds the
    /// estimate, and a higher confidence widens it.
    #[test]
    fn clopper_pearson_is_symmetric_and_nested(n in 1u64..400, frac in 0.0f64..=1.0) {
        let k = ((n as f64) * frac).round() as u64;
        let (lo, hi) = clopper_pearson(k, n, 0.95);
        let (lo2, hi2) = clopper_pearson(n - k, n, 0.95);
        prop_assert!((lo - (1.0 - hi2)).abs() < 1e-9 && (hi - (1.0 - lo2)).abs() < 1e-9);
        let p = k as f64 / n as f64;
        prop_assert!(lo <= p + 1e-12 && p <= hi + 1e-12);
        let (w_lo, w_hi) = clopper_pearson(k, n, 0.99);
        prop_assert!(w_lo <= lo + 1e-12 && w_hi >= hi - 1e-12);
    }
}

/// The shipped actuated scenario over 25 s (long past every t_s flown).
fn actuated_short() -> Scenario {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let mut s = Scenario::load(&root.join("scenarios/actuated.ron")).unwrap();
    s.sim.t_end_s = 25.0;
    s.sim.log_interval_s = 0.0;
    s
}

fn opts(t_s: Vec<f64>) -> VerifyOptions {
    VerifyOptions {
        controller: None,
        t_s,
        eps: 0.05,
    }
}

/// The a-priori answer (t_s >= 13 s for every airship of the box) is what
/// the batches measure: t_s = 10 s never converges by t_s, 13 s always; the
/// files are the same bytes with one or two workers, and a rerun resumes
/// every batch from its journal to the same bytes.
#[test]
fn verify_confirms_the_a_priori_answer_deterministically() {
    let s = actuated_short();
    let p = s.prepare().unwrap();
    let f = feasibility(
        &s,
        &p,
        &FeasibilityOptions {
            t_s: vec![10.0, 13.0],
            step_s: 0.01,
            controller: None,
        },
    )
    .unwrap();
    let dir = temp_dir("verify");
    let one = dir.join("one");
    let v = verify(&s, &opts(vec![13.0, 10.0]), &cfg(&one, 12, 1), Some(&f)).unwrap();
    assert_eq!(
        v.cases.iter().map(|c| c.t_s).collect::<Vec<_>>(),
        vec![10.0, 13.0]
    );
    assert_eq!((v.cases[0].converged_by_t_s, v.cases[0].samples), (0, 12));
    assert_eq!((v.cases[1].converged_by_t_s, v.cases[1].samples), (12, 12));
    assert_eq!(v.cases[0].a_priori_worst, Some(false));
    assert_eq!(v.cases[1].a_priori_worst, Some(true));
    // 12 of 12 bounds P at 0.025^(1/12) = 0.735: not enough for eps = 0.05,
    // and the verdict says how many would be.
    assert_eq!(v.verified_minimal_t_s, None);
    assert!(v.verdict.contains("fly at least 72"), "{}", v.verdict);
    let two = dir.join("two");
    let mut c2 = cfg(&two, 12, 2);
    c2.stop_after = None;
    verify(&s, &opts(vec![10.0, 13.0]), &c2, Some(&f)).unwrap();
    for name in [
        "verify.json",
        "verify.svg",
        "t_s-10/summary.json",
        "t_s-13/samples.csv",
    ] {
        assert_eq!(
            std::fs::read(one.join(name)).unwrap(),
            std::fs::read(two.join(name)).unwrap(),
            "{name} differs between 1 and 2 workers"
        );
    }
    // A rerun computes nothing and writes the same bytes.
    let before = std::fs::read(one.join("verify.json")).unwrap();
    verify(&s, &opts(vec![10.0, 13.0]), &cfg(&one, 12, 1), Some(&f)).unwrap();
    assert_eq!(std::fs::read(one.join("verify.json")).unwrap(), before);
    // With eps = 0.3 the 12 airships verify t_s = 13 s.
    let loose = VerifyOptions {
        eps: 0.3,
        ..opts(vec![10.0, 13.0])
    };
    let v = verify(&s, &loose, &cfg(&one, 12, 1), None).unwrap();
    assert_eq!(v.verified_minimal_t_s, Some(13.0));
    assert!(
        v.verdict.starts_with("verified: t_s >= 13 s"),
        "{}",
        v.verdict
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// Bad arguments are refused before anything is written.
#[test]
fn verify_refuses_bad_input_before_running() {
    let s = actuated_short();
    let dir = temp_dir("verify-bad");
    let out = dir.join("out");
    let arg = |r: Result<_, FeasibilityError>| match r {
        Err(FeasibilityError::InvalidArgument { arg, .. }) => arg,
        other => panic!("{other:?}"),
    };
    for eps in [0.0, 1.0, f64::NAN] {
        let o = VerifyOptions {
            eps,
            ..opts(vec![13.0])
        };
        assert_eq!(arg(verify(&s, &o, &cfg(&out, 4, 1), None)), "--eps");
    }
    for t in [vec![], vec![0.0], vec![-3.0], vec![f64::NAN]] {
        assert_eq!(arg(verify(&s, &opts(t), &cfg(&out, 4, 1), None)), "--t-s");
    }
    let o = VerifyOptions {
        controller: Some("nope".into()),
        ..opts(vec![13.0])
    };
    assert_eq!(arg(verify(&s, &o, &cfg(&out, 4, 1), None)), "--controller");
    let sharded = cfg(&out, 4, 1).shard(montecarlo::Shard::new(0, 2).unwrap());
    assert_eq!(
        arg(verify(&s, &opts(vec![13.0]), &sharded, None)),
        "--shard"
    );
    assert!(!out.exists(), "nothing written");
    let _ = std::fs::remove_dir_all(&dir);
}
