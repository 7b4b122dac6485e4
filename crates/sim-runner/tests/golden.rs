//! `val_*`: agreement with the independent Python reference in
//! `scripts/reference/airship_reference.py`, written from SPEC.md alone
//! (dense 6x6 algebra, Gaussian elimination; see its README). The golden
//! files in `tests/golden/` are that script's output; regenerate them with
//! the commands in `scripts/reference/README.md`.

use airship_model::State;
use closed_loop::{Observer, StepView};
use controllers::ControlOutput;
use serde_json::Value;
use sim_runner::Scenario;

struct AtSteps {
    steps: Vec<u64>,
    k: u64,
    got: Vec<(State, ControlOutput)>,
}

impl Observer for AtSteps {
    fn observe(&mut self, s: &StepView<'_>) {
        if self.steps.contains(&self.k) {
            self.got.push((*s.state, *s.control));
        }
        self.k += 1;
    }
}

/// Relative tolerances of one sample (scaled by `max(|v|, 1)`, `s` by
/// `max(|s|, 1e-3)`).
struct Tol {
    eta: f64,
    nu: f64,
    s: f64,
    u: f64,
}

/// How closely the two implementations agree at `t` of `file`.
///
/// Up to 20 s, and for the TS-NTSMC throughout: 1e-9, rounding only (a
/// wrong term of `M_eta^-1` moves `eta` by millimetres; see the reference
/// README). The NTSMC over 400 s: the state stays within 1e-9 to 300 s
/// (measured 5e-11), `s = e + c e_dot^(5/3)` amplifies the rounding of
/// `e_dot` (measured 7e-9). From the final approach on (338 s, 400 s) the
/// law runs on the eps guard with `||h||` near `sqrt(eps)`, where one
/// evaluation at the threshold flips with rounding: measured 5e-7 (eta),
/// 3e-5 (nu), 1.4e-5 (s), 4e-4 (u). The bounds below leave a margin of
/// about 20; a modelling error moves these by orders of magnitude more, and
/// the convergence time is compared to the step besides.
fn tolerances(file: &str, t: f64) -> Tol {
    let exact = Tol {
        eta: 1e-9,
        nu: 1e-9,
        s: 1e-9,
        u: 1e-6,
    };
    if file != "reference_ntsmc_400.json" || t <= 20.0 {
        exact
    } else if t <= 300.0 {
        Tol { s: 1e-7, ..exact }
    } else {
        Tol {
            eta: 1e-5,
            nu: 1e-3,
            s: 1e-3,
            u: 1e-2,
        }
    }
}

/// Runs the paper scenario's `controller` to the golden file's horizon and
/// compares the state and the law's output at its sample times, its
/// position convergence time (to the step: both count `k * dt` steps), and
/// for the NTSMC the steps with the eps guard active.
fn check_against(file: &str, controller: usize) {
    let text = std::fs::read_to_string(
        crate::root()
            .join("crates/sim-runner/tests/golden")
            .join(file),
    )
    .unwrap();
    let golden: Value = serde_json::from_str(&text).unwrap();
    let samples = golden["samples"].as_array().unwrap();
    let mut scenario = Scenario::paper();
    scenario.sim.t_end_s = golden["t_end_s"].as_f64().unwrap();
    let p = scenario.prepare().unwrap();
    let dt = p.sim.dt_s;
    assert_eq!(golden["dt_s"].as_f64(), Some(dt));
    if let Some(t_s) = golden["specified_time_s"].as_f64() {
        assert_eq!(
            scenario.controllers[controller].law.specified_time_s(),
            Some(t_s),
            "{file}: the controller's t_s"
        );
    }
    // A sample at t is the state at the start of step round(t/dt); one at
    // t_end is the final state, which the runner observes last.
    let steps: Vec<u64> = samples
        .iter()
        .map(|s| (s["t_s"].as_f64().unwrap() / dt).round() as u64)
        .collect();
    let mut obs = AtSteps {
        steps,
        k: 0,
        got: Vec::new(),
    };
    let mut law = p.controllers[controller];
    if let Some(kappa) = golden["kappa"].as_f64() {
        let mut cfg = controllers::NtsmcParams::paper(kappa);
        cfg.eps = golden["eps"].as_f64().unwrap_or(cfg.eps);
        law = controllers::AnyLaw::Ntsmc(cfg.build(p.nominal).unwrap()).into();
    }
    let run = closed_loop::fly_one(&p.flight(), &law, &p.sample(), &mut obs);
    assert_eq!(obs.got.len(), samples.len());
    let vec6 = |v: &Value| -> [f64; 6] { std::array::from_fn(|i| v[i].as_f64().unwrap()) };
    for (s, (x, out)) in samples.iter().zip(&obs.got) {
        let t = s["t_s"].as_f64().unwrap();
        let (eta, nu, sv, u) = (
            vec6(&s["eta"]),
            vec6(&s["nu"]),
            vec6(&s["s"]),
            vec6(&s["u"]),
        );
        let tol = tolerances(file, t);
        for i in 0..6 {
            assert!(
                (x.eta[i] - eta[i]).abs() <= tol.eta * eta[i].abs().max(1.0),
                "{file} t={t} eta[{i}]: {} vs {}",
                x.eta[i],
                eta[i]
            );
            assert!(
                (x.nu[i] - nu[i]).abs() <= tol.nu * nu[i].abs().max(1.0),
                "{file} t={t} nu[{i}]: {} vs {}",
                x.nu[i],
                nu[i]
            );
            assert!(
                (out.s[i] - sv[i]).abs() <= tol.s * sv[i].abs().max(1e-3),
                "{file} t={t} s[{i}]: {} vs {}",
                out.s[i],
                sv[i]
            );
            assert!(
                (out.u[i] - u[i]).abs() <= tol.u * u[i].abs().max(1.0),
                "{file} t={t} u[{i}]: {} vs {}",
                out.u[i],
                u[i]
            );
        }
    }
    let theirs = golden["position_convergence_time_s"].as_f64();
    let ours = run.metrics.convergence_time_s;
    match (ours, theirs) {
        (Some(a), Some(b)) => assert!(
            (a - b).abs() < 0.5 * dt,
            "{file}: convergence at {a} s here, {b} s in the reference"
        ),
        (a, b) => assert_eq!(a, b, "{file}: convergence"),
    }
    if let Some(g) = golden["eps_dominant_steps"].as_u64() {
        // The guard switches where ||h||² crosses eps ~ 1e-12 after
        // convergence: an evaluation that close to the threshold can flip
        // with rounding (dense Gauss-Jordan there, 3x3 blocks here).
        let ours = run.metrics.guard_activations;
        assert!(
            ours.abs_diff(g) <= 3,
            "{file}: {ours} guard steps here, {g} in the reference"
        );
    }
}

#[test]
fn val_ts_ntsmc_20_matches_the_python_reference() {
    check_against("reference_ts20.json", 1);
}

#[test]
fn val_ntsmc_matches_the_python_reference() {
    check_against("reference_ntsmc.json", 0);
}

/// t_s = 30 s to 35 s: the state through convergence and after t_s, and
/// the convergence time (29.489 s in both).
#[test]
fn val_ts_ntsmc_30_matches_the_python_reference() {
    check_against("reference_ts30.json", 2);
}

/// The NTSMC at the shipped kappa over the paper's 400 s: the state at
/// 20-400 s, the convergence time (338.113 s in both) and the guard count.
#[test]
fn val_ntsmc_at_the_shipped_kappa_matches_the_python_reference_to_400_s() {
    let text = std::fs::read_to_string(
        crate::root().join("crates/sim-runner/tests/golden/reference_ntsmc_400.json"),
    )
    .unwrap();
    let golden: Value = serde_json::from_str(&text).unwrap();
    assert_eq!(
        golden["kappa"].as_f64(),
        Some(sim_runner::scenario::PAPER_NTSMC_KAPPA),
        "the reference ran the shipped kappa"
    );
    check_against("reference_ntsmc_400.json", 0);
}
