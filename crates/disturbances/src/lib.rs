//! # disturbances
//!
//! What the world does to the airship that the controller does not know
//! about (`SPEC.md` section 5): external wrenches added to the control wrench,
//! and random dispersions of the plant's parameters for Monte Carlo batches.
//!
//! ## Disturbance wrenches
//! The plant integrates `M V_dot + C(V) V + D(V) V + g(eta) = tau + tau_dist`
//! (SPEC 2), where `tau_dist = sum_j w_j(t, state)` is a body-frame wrench
//! `[X, Y, Z, K, M, N]` in N and N·m. Each member implements [`Disturbance`];
//! a [`DisturbanceSet`] sums them. Models, as written in scenario files
//! ([`DisturbanceModel`]):
//!
//! - `BodySinusoid`: `w_axis = amplitude cos(omega t + phase)` on one body
//!   axis. The paper's disturbance is `0.2 cos(pi t / 100)` N in sway
//!   ([`DisturbanceModel::paper_lateral`], [`DisturbanceSet::paper`]).
//! - `ConstantBody`: a fixed body wrench.
//! - `ConstantEarthForce`: a force `f_E` fixed in the NED earth frame (a
//!   steady wind load) at the CG: `w = [R^T f_E ; 0]`, with `R` the
//!   body-to-earth rotation of SPEC 1.
//! - `DrydenGust`: MIL-F-8785C turbulence, a force at the CG
//!   `w = [R^T Rz(azimuth) diag(k) v_g(t) ; 0]`, where the gust velocity in
//!   gust axes `v_g,i(t) = sum_k a_i cos(omega_ik t + phi_ik)` realises the
//!   Dryden spectra ([`dryden_psd`]):
//!   `Phi_u = sigma_u² (2 L_u / (pi V)) / (1 + (L_u omega / V)²)`,
//!   `Phi_v,w = sigma² (L / (pi V)) (1 + 3 (L omega / V)²) / (1 + (L omega / V)²)²`.
//!   The `N` frequencies split each spectrum into bins of equal power,
//!   `a_i = sqrt(2 sigma_i² / N)` (so `sum a²/2 = sigma²` exactly), and the
//!   phases are drawn once from the model's seed. See [`GustField`].
//!
//!
//! ## Winds
//! `SteadyWind` and `DrydenWind` move the air instead of pushing the hull:
//! [`Disturbance::air`] gives the earth-frame wind `w(t)` and `w_dot(t)`,
//! which the plant turns into relative-velocity damping and added mass
//! (`airship_model::Dynamics::body_acceleration_in_air`). Winds add up; a
//! still one (all zero) is left out of the set. A `DrydenWind` is the
//! spectral sum of a [`GustField`] sampled at knots `t_i = i h` (velocity
//! and derivative, exact) and joined by cubic Hermite interpolation
//! ([`WindField`]), which [`DisturbanceSet::tabulate`] caches over a
//! horizon with the same bits.
//!
//! Every wrench is a deterministic, smooth function of `(t, state)` with no
//! hidden state, so RK4 and adaptive integrators may evaluate it at any stage
//! time, in any order. Building ([`DisturbanceModel::build`],
//! [`DisturbanceSet::from_models`]) validates and precomputes; evaluation
//! allocates nothing and draws nothing.
//!
//! ## Parameter dispersions
//! Each listed parameter is `p_true = p_nom (1 + d)` with `d` independent,
//! uniform on `[-h, h]` (default `h = 0.15`, the paper's ±15 %) or normal
//! `N(0, sigma²)` truncated to `[-bound, bound]` ([`Distribution`],
//! [`Dispersion`]). A [`Dispersion`] yields an
//! [`airship_model::Perturbation`] of factors `1 + d` (1 for unlisted
//! parameters); [`airship_model::AirshipParams::perturbed`] applies it, so zero
//! nominal values stay zero. Only the plant is perturbed.
//!
//! ## Seeding rule
//! Every random draw comes from [`rand_pcg::Pcg64Mcg`], a named, value-stable
//! generator (never `StdRng`), seeded from integers through SplitMix64.
//! Monte Carlo sample `k` uses [`sample_rng`]`(master_seed, k)`: it depends
//! only on `(master_seed, k)`, never on the thread count, the shard layout or
//! the order of execution. A gust's phases depend only on its `seed`
//! ([`DisturbanceModel::for_sample`] derives a per-sample gust seed the same
//! way). Its per-call cosines use `+` and `*` only (no system libm); the one
//! libm dependence left is `tan`/`sin` in the frequency table at build time,
//! which platforms' libms agree on to an ulp. Golden tests pin the streams, a
//! dispersion sample and a gust value.
//!
//! ## Units
//! SI throughout: s, m, m/s, rad, rad/s, N, N·m. Field names carry their unit.
//!
//! ## Example
//! ```
//! use airship_model::{AirshipParams, Kinematics, ParamId, State};
//! use disturbances::{Disturbance, DisturbanceModel, DisturbanceSet, Dispersion};
//!
//! let state = State {
//!     eta: [50.0, -50.0, 10.0, 0.01, 0.01, 0.01],
//!     nu: [15.0, 2.5, 0.0, 0.001, 0.001, 0.0],
//! };
//! let kin = Kinematics::new(&state.eta)?;
//!
//! // The paper's sway force at t = 100 s: 0.2 cos(pi) = -0.2 N.
//! let paper = DisturbanceSet::paper();
//! let w = paper.wrench(100.0, &state, &kin);
//! assert!((w[1] + 0.2).abs() < 1e-12 && w[0] == 0.0);
//!
//! // The paper's force plus a steady 0.5 N wind from the north and a gust.
//! let set = DisturbanceSet::from_models(&[
//!     DisturbanceModel::paper_lateral(),
//!     DisturbanceModel::ConstantEarthForce { force_n: [-0.5, 0.0, 0.0] },
//!     DisturbanceModel::dryden_low_altitude(10.0, 3.0, 15.0, 64, 7, [0.2; 3])?,
//! ])?;
//! let w = set.wrench(12.5, &state, &kin);
//! assert!(w.iter().all(|x| x.is_finite()));
//!
//! // Sample 3 of a Monte Carlo batch with master seed 42: a pure function of (42, 3).
//! let dispersion = Dispersion::paper();
//! let p = dispersion.sample_at(42, 3);
//! assert_eq!(p, dispersion.sample_at(42, 3));
//! assert!((p.get(ParamId::M) - 1.0).abs() <= 0.15);
//! assert_eq!(p.get(ParamId::BuoyancyRatio), 1.0);
//! let true_params = AirshipParams::paper().perturbed(&p)?;
//! assert_eq!(true_params.i_p_kg_m2, 0.0);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

mod dispersion;
mod error;
mod gust;
mod model;
mod seed;

pub use dispersion::{Dispersion, Distribution};
pub use error::DisturbanceError;
pub use gust::{DrydenAxis, GustField, WindField, dryden_psd};
pub use model::{
    BodyAxis, BuiltDisturbance, CustomDisturbance, Disturbance, DisturbanceModel, DisturbanceSet,
    Dryden, MAX_GUST_COMPONENTS, TimeParts,
};
pub use seed::{sample_rng, stream_rng, stream_seed, unit_f64};

/// The crate's generator, re-exported so callers need not depend on `rand_pcg`.
pub use rand_pcg::Pcg64Mcg;
