//! `val_*`: agreement with the independent Python reference in
//! `scripts/reference/airship_reference.py`, written from SPEC.md alone
//! (dense 6x6 algebra, Gaussian elimination; see its README). The golden
//! files in `tests/golden/` are that script's output; regenerate them with
//! the commands in `scripts/reference/README.md`.

use airship_model::State;
use controllers::{ControlOutput, RefSample};
use serde_json::Value;
use sim_runner::{Observer, Scenario, simulate};

struct AtSteps {
    steps: Vec<u64>,
    k: u64,
    got: Vec<(State, ControlOutput)>,
}

impl Observer for AtSteps {
    fn sample(
        &mut self,
        _t: f64,
        x: &State,
        _r: &RefSample,
        out: &ControlOutput,
        _tau: &[f64; 6],
        _log: bool,
    ) {
        if self.steps.contains(&self.k) {
            self.got.push((*x, *out));
        }
        self.k += 1;
    }
}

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
    scenario.sim.t_end_s = 20.001;
    let p = scenario.prepare().unwrap();
    let steps: Vec<u64> = samples
        .iter()
        .map(|s| (s["t_s"].as_f64().unwrap() * 1000.0).round() as u64)
        .collect();
    let mut obs = AtSteps {
        steps,
        k: 0,
        got: Vec::new(),
    };
    let mut law = p.controllers[controller];
    if let Some(kappa) = golden["kappa"].as_f64() {
        // The reference was run at kappa = 2.79 (SPEC 4.1's round figure).
        let mut cfg = controllers::NtsmcParams::paper(kappa);
        cfg.eps = golden["eps"].as_f64().unwrap_or(cfg.eps);
        law = controllers::AnyController::Ntsmc(cfg.build(p.nominal).unwrap());
    }
    simulate(
        &p.plant,
        &mut law,
        &p.reference,
        &p.disturbances,
        p.initial,
        &p.sim,
        &p.metrics,
        &mut obs,
    );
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
        for i in 0..6 {
            // 1e-9 m (or rad): rounding differences only; a wrong term of
            // M_eta^-1 moves eta by millimetres (see the reference README).
            assert!(
                (x.eta[i] - eta[i]).abs() <= 1e-9 * eta[i].abs().max(1.0),
                "t={t} eta[{i}]: {} vs {}",
                x.eta[i],
                eta[i]
            );
            assert!(
                (x.nu[i] - nu[i]).abs() <= 1e-9 * nu[i].abs().max(1.0),
                "t={t} nu[{i}]: {} vs {}",
                x.nu[i],
                nu[i]
            );
            assert!(
                (out.s[i] - sv[i]).abs() <= 1e-9 * sv[i].abs().max(1e-3),
                "t={t} s[{i}]: {} vs {}",
                out.s[i],
                sv[i]
            );
            assert!(
                (out.u[i] - u[i]).abs() <= 1e-6 * u[i].abs().max(1.0),
                "t={t} u[{i}]: {} vs {}",
                out.u[i],
                u[i]
            );
        }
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
