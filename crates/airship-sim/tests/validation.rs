//! Every validation branch of the scenario schema, one bad input each.
//!
//! One table: each row edits the text of `scenarios/paper.ron` or
//! `scenarios/helix_gusts.ron`, and names the field path the error must
//! report and a piece of text the line it points at must contain.
//! `Scenario::from_ron` must return that error (or a RON `Parse` error for
//! the RON-level rows) with a location on that line. Only field paths,
//! lines, columns and the error kind are asserted, never a value's text or
//! a whole message. Every failing row is reported in one assertion.
//!
//! `KNOWN_BAD` lists the rows that fail today, each with the problem it
//! shows: the test checks they still fail that way, so a fix (or a new way
//! of failing) is noticed and the entry updated.
//!
//! `VALIDATION_PRINT=1` prints every row's message and every known-bad
//! row's problems (run with `--nocapture`).

use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::{Path, PathBuf};
use std::process::Command;

use sim_runner::{Scenario, ScenarioError};

/// Which shipped scenario a row edits.
#[derive(Clone, Copy, Debug)]
enum Base {
    Paper,
    Helix,
}

/// How a row edits the scenario text.
enum Edit {
    /// Replace occurrence `nth` (0-based) of `from` with `to`.
    Replace {
        from: String,
        to: String,
        nth: usize,
    },
    /// Any other change.
    With(fn(&str) -> String),
}

/// What the edited scenario must give.
enum Expect {
    /// `ScenarioError::Invalid` naming `field`, located on a line that
    /// contains `line_has`; when `line_has` contains the field's last key,
    /// the column (in characters) is at that key.
    Invalid { field: String, line_has: String },
    /// `ScenarioError::Parse` on a line that contains `line_has`, naming
    /// `field` when one is given.
    Parse {
        line_has: String,
        field: Option<String>,
    },
}

struct Row {
    name: String,
    base: Base,
    edit: Edit,
    expect: Expect,
}

/// Rows that fail today, with the text of the problem they show (a
/// substring of what [`check`] reports). The commit that added this file
/// describes each with its input and output.
const KNOWN_BAD: &[(&str, &str)] = &[
    // Empty: every branch gives the right field, line and column.
];

fn rep(from: impl Into<String>, to: impl Into<String>) -> Edit {
    Edit::Replace {
        from: from.into(),
        to: to.into(),
        nth: 0,
    }
}

fn rep_nth(from: impl Into<String>, to: impl Into<String>, nth: usize) -> Edit {
    Edit::Replace {
        from: from.into(),
        to: to.into(),
        nth,
    }
}

/// A row expecting `Invalid` at `field`, on the line with `line_has`.
fn inv(
    name: impl Into<String>,
    base: Base,
    edit: Edit,
    field: impl Into<String>,
    line_has: impl Into<String>,
) -> Row {
    Row {
        name: name.into(),
        base,
        edit,
        expect: Expect::Invalid {
            field: field.into(),
            line_has: line_has.into(),
        },
    }
}

/// A row expecting a RON `Parse` error on the line with `line_has`.
fn parse(name: &str, base: Base, edit: Edit, line_has: &str) -> Row {
    Row {
        name: name.into(),
        base,
        edit,
        expect: Expect::Parse {
            line_has: line_has.into(),
            field: None,
        },
    }
}

/// [`parse`], the error also naming the field being read.
fn parse_in(name: &str, base: Base, edit: Edit, line_has: &str, field: &str) -> Row {
    Row {
        expect: Expect::Parse {
            line_has: line_has.into(),
            field: Some(field.into()),
        },
        ..parse(name, base, edit, line_has)
    }
}

/// `(v0, v1, ...)` with element `i` replaced by `bad`.
fn tuple_with(values: &[&str], i: usize, bad: &str) -> String {
    let parts: Vec<&str> = values
        .iter()
        .enumerate()
        .map(|(j, v)| if j == i { bad } else { v })
        .collect();
    format!("({})", parts.join(", "))
}

/// `(v0, v1, ...)`.
fn tuple(values: &[&str]) -> String {
    format!("({})", values.join(", "))
}

/// A value that is not finite, cycling through NaN and both infinities.
fn non_finite(i: usize) -> &'static str {
    ["NaN", "inf", "-inf"][i % 3]
}

/// `controllers: [...]` replaced by an empty list.
fn empty_controllers(t: &str) -> String {
    let start = t.find("controllers: [").expect("controllers");
    format!("{}controllers: [],\n)\n", &t[..start])
}

/// The one table.
fn table() -> Vec<Row> {
    use Base::{Helix, Paper};
    let mut rows = Vec::new();
    let mut add = |r: Row| rows.push(r);

    // ---- scenario.rs `prepare`: name ------------------------------------
    add(inv(
        "name_empty",
        Paper,
        rep("name: \"paper\"", "name: \"\""),
        "name",
        "name: \"\"",
    ));
    add(inv(
        "name_blank",
        Paper,
        rep("name: \"paper\"", "name: \"  \""),
        "name",
        "name: \"  \"",
    ));

    // ---- airship-model params.rs `AirshipParams::validate` --------------
    // (field, value in paper.ron, bad values: positive fields get 0, a
    // negative and a non-finite; non-negative ones a negative and a
    // non-finite; free ones a non-finite.)
    let airship: [(&str, &str, &[&str]); 14] = [
        ("m_kg", "9.5", &["0.0", "-9.5", "NaN", "inf"]),
        ("m_u_kg", "1.2", &["-1.2", "inf"]),
        ("m_v_kg", "7.5", &["-7.5", "NaN"]),
        ("m_w_kg", "7.5", &["-0.1", "-inf"]),
        ("i_x_kg_m2", "2.2", &["0.0", "-2.2", "NaN"]),
        ("i_y_kg_m2", "19.0", &["0.0", "inf"]),
        ("i_z_kg_m2", "19.2", &["0.0", "-19.2"]),
        ("i_p_kg_m2", "0.0", &["-0.1", "NaN"]),
        ("i_q_kg_m2", "9.1", &["-9.1", "inf"]),
        ("i_r_kg_m2", "9.1", &["-9.1", "NaN"]),
        ("x_c_m", "0.0", &["NaN", "inf"]),
        ("y_c_m", "0.0", &["-inf"]),
        ("z_c_m", "-0.05", &["NaN"]),
        ("buoyancy_ratio", "1.0", &["-1.0", "NaN", "inf"]),
    ];
    for (field, good, bads) in airship {
        for (k, bad) in bads.iter().enumerate() {
            let to = format!("{field}: {bad}");
            add(inv(
                format!("airship_{field}_{k}"),
                Paper,
                rep(format!("{field}: {good}"), to.clone()),
                format!("airship.{field}"),
                to,
            ));
        }
    }
    for (k, bad) in ["0.0", "-9.81", "NaN", "inf"].iter().enumerate() {
        let to = format!("g0_m_s2: {bad},");
        add(inv(
            format!("airship_g0_m_s2_{k}"),
            Paper,
            rep("buoyancy_ratio: 1.0,", format!("buoyancy_ratio: 1.0, {to}")),
            "airship.g0_m_s2",
            to,
        ));
    }
    let zeros = ["0.0"; 6];
    for kind in ["linear", "quadratic"] {
        for i in 0..6 {
            let bad = if i % 2 == 0 {
                "-1.0"
            } else {
                non_finite(i / 2)
            };
            let tuple = tuple_with(&zeros, i, bad);
            add(inv(
                format!("airship_damping_{kind}_{i}"),
                Paper,
                rep(
                    "buoyancy_ratio: 1.0,",
                    format!("buoyancy_ratio: 1.0,\n        damping: ({kind}: {tuple}),"),
                ),
                format!("airship.damping.{kind}[{i}]"),
                format!("damping: ({kind}:"),
            ));
        }
    }

    // ---- scenario.rs `plant_params`: Factors and Sample ------------------
    for (name, from, to, field) in [
        ("m_kg: 1.15", "m_kg: 0.0", "m_kg", "zero"),
        ("m_v_kg: 1.15", "m_v_kg: -1.15", "m_v_kg", "negative"),
        ("m_w_kg: 1.15", "m_w_kg: NaN", "m_w_kg", "nan"),
        ("m_kg: 1.15", "m_kg: inf", "m_kg", "inf"),
    ]
    .map(|(from, to, f, n)| (format!("plant_factor_{f}_{n}"), from, to, f))
    {
        add(inv(
            name,
            Helix,
            rep(from, to),
            format!("plant.{field}"),
            to,
        ));
    }
    // A valid factor that makes a parameter overflow: the perturbed
    // airship's validation (AirshipParams::perturbed -> validate).
    add(inv(
        "plant_factor_overflow",
        Helix,
        rep("m_kg: 1.15,", "m_kg: 1e308,"),
        "plant.m_kg",
        "m_kg: 1e308",
    ));
    add(inv(
        "plant_factor_overflow_inertia",
        Paper,
        rep("plant: Nominal", "plant: Factors({i_x_kg_m2: 1e308})"),
        "plant.i_x_kg_m2",
        "i_x_kg_m2: 1e308",
    ));
    // Sample: a nominal mass at f64::MAX perturbed upwards (sample 0 of
    // seed 2 draws the factor 1.068 for m_kg) overflows; the error is the
    // plant's, not the (valid) nominal airship's.
    add(inv(
        "plant_sample_overflow",
        Paper,
        Edit::With(|t| {
            t.replace("m_kg: 9.5,", "m_kg: 1.7976931348623157e308,")
                .replace(
                    "dispersion: (distribution: Uniform(half_width: 0.15)),",
                    "dispersion: (distribution: Uniform(half_width: 0.15), params: [m_kg]),",
                )
                .replace("plant: Nominal", "plant: Sample(seed: 2, index: 0)")
        }),
        "plant.m_kg",
        "plant: Sample",
    ));
    // A plant factor listed twice: the dispersion rejects a repeated
    // parameter; the plant's factor map should too.
    add(parse_in(
        "plant_factor_duplicate",
        Helix,
        rep("m_w_kg: 1.15}", "m_w_kg: 1.15, m_kg: 1.2}"),
        "plant: Factors",
        "plant.m_kg",
    ));

    // ---- scenario.rs `prepare`: initial state ----------------------------
    let initial = [
        ("pose.x_m", "x_m: 50.0"),
        ("pose.y_m", "y_m: -50.0"),
        ("pose.z_m", "z_m: 10.0"),
        ("pose.roll_rad", "roll_rad: 0.01"),
        ("pose.pitch_rad", "pitch_rad: 0.01"),
        ("pose.yaw_rad", "yaw_rad: 0.01"),
        ("velocity.u_m_s", "u_m_s: 15.0"),
        ("velocity.v_m_s", "v_m_s: 2.5"),
        ("velocity.w_m_s", "w_m_s: 0.0"),
        ("velocity.p_rad_s", "p_rad_s: 0.001"),
        ("velocity.q_rad_s", "q_rad_s: 0.001"),
        ("velocity.r_rad_s", "r_rad_s: 0.0"),
    ];
    for (i, (field, from)) in initial.iter().enumerate() {
        let key = from.split(':').next().unwrap();
        let to = format!("{key}: {}", non_finite(i));
        add(inv(
            format!("initial_{key}"),
            Paper,
            rep(*from, to.clone()),
            format!("initial.{field}"),
            to,
        ));
    }
    for (k, pitch) in [
        "1.5707963267948966",
        "-1.5707963267948966",
        "1.5707968",
        "4.71238898038469",
    ]
    .iter()
    .enumerate()
    {
        let to = format!("pitch_rad: {pitch}");
        add(inv(
            format!("initial_pitch_singular_{k}"),
            Paper,
            rep("pitch_rad: 0.01", to.clone()),
            "initial.pose.pitch_rad",
            to,
        ));
    }

    // ---- reference.rs `ReferenceConfig::validate`, `Term`, `Helix` -------
    add(inv(
        "ref_sine_amplitude",
        Paper,
        rep("amplitude: 180.0", "amplitude: NaN"),
        "reference.x[0].amplitude",
        "amplitude: NaN",
    ));
    add(inv(
        "ref_sine_omega",
        Paper,
        rep("omega_rad_s: 0.02", "omega_rad_s: inf"),
        "reference.y[0].omega_rad_s",
        "omega_rad_s: inf",
    ));
    add(inv(
        "ref_sine_phase",
        Paper,
        rep("omega_rad_s: 0.01)", "omega_rad_s: 0.01, phase_rad: -inf)"),
        "reference.x[0].phase_rad",
        "phase_rad: -inf",
    ));
    add(inv(
        "ref_constant_z",
        Paper,
        rep("z: [Constant(10.0)]", "z: [Constant(NaN)]"),
        "reference.z[0].Constant",
        "Constant(NaN)",
    ));
    add(inv(
        "ref_constant_yaw",
        Paper,
        rep("yaw: [Constant(0.02)]", "yaw: [Constant(inf)]"),
        "reference.yaw[0].Constant",
        "Constant(inf)",
    ));
    add(inv(
        "ref_ramp_roll",
        Paper,
        rep(
            "yaw: [Constant(0.02)],",
            "yaw: [Constant(0.02)],\n        roll: [Ramp(rate: NaN)],",
        ),
        "reference.roll[0].rate",
        "Ramp(rate: NaN)",
    ));
    add(inv(
        "ref_second_term_pitch",
        Paper,
        rep(
            "yaw: [Constant(0.02)],",
            "yaw: [Constant(0.02)],\n        pitch: [\n            Constant(0.0),\n            Sine(amplitude: 0.1, omega_rad_s: -inf),\n        ],",
        ),
        "reference.pitch[1].omega_rad_s",
        "omega_rad_s: -inf",
    ));
    add(inv(
        "helix_centre_x",
        Helix,
        rep("centre_m: (0.0, 0.0)", "centre_m: (NaN, 0.0)"),
        "reference.Helix.centre_m[0]",
        "centre_m: (NaN",
    ));
    add(inv(
        "helix_centre_y",
        Helix,
        rep("centre_m: (0.0, 0.0)", "centre_m: (0.0, inf)"),
        "reference.Helix.centre_m[1]",
        "centre_m: (0.0, inf)",
    ));
    add(inv(
        "helix_z0",
        Helix,
        rep("z0_m: 0.0", "z0_m: NaN"),
        "reference.Helix.z0_m",
        "z0_m: NaN",
    ));
    add(inv(
        "helix_z_rate",
        Helix,
        rep("z_rate_m_s: -0.5", "z_rate_m_s: -inf"),
        "reference.Helix.z_rate_m_s",
        "z_rate_m_s: -inf",
    ));
    for (k, bad) in ["0.0", "-60.0", "NaN", "inf"].iter().enumerate() {
        add(inv(
            format!("helix_radius_{k}"),
            Helix,
            rep("radius_m: 60.0", format!("radius_m: {bad}")),
            "reference.Helix.radius_m",
            format!("radius_m: {bad}"),
        ));
    }
    for (k, bad) in ["0.0", "-0.0", "NaN", "inf"].iter().enumerate() {
        add(inv(
            format!("helix_omega_{k}"),
            Helix,
            rep("omega_rad_s: 0.0166667", format!("omega_rad_s: {bad}")),
            "reference.Helix.omega_rad_s",
            format!("omega_rad_s: {bad}"),
        ));
    }
    add(inv(
        "helix_heading_fixed",
        Helix,
        rep("heading: Tangent", "heading: Fixed(NaN)"),
        "reference.Helix.heading",
        "heading: Fixed(NaN)",
    ));

    // ---- actuators lib.rs `ActuatorConfig::build` ------------------------
    const BOX: &str = "x_n: 5.0, y_n: 5.0, z_n: 5.0, roll_n_m: 1.0, pitch_n_m: 2.0, yaw_n_m: 2.0";
    let with_actuators = |section: String| {
        rep(
            "    sim: (t_end_s",
            format!("    actuators: {section},\n    sim: (t_end_s"),
        )
    };
    for (i, axis) in ["x_n", "y_n", "z_n", "roll_n_m", "pitch_n_m", "yaw_n_m"]
        .iter()
        .enumerate()
    {
        for (bad, what) in [("0.0", "zero"), ("-1.0", "negative"), ("NaN", "nan")] {
            let max = BOX
                .split(", ")
                .enumerate()
                .map(|(j, kv)| {
                    if j == i {
                        format!("{axis}: {bad}")
                    } else {
                        kv.to_string()
                    }
                })
                .collect::<Vec<_>>()
                .join(",\n        ");
            add(inv(
                format!("actuators_box_max_{axis}_{what}"),
                Paper,
                with_actuators(format!("WrenchBox(max: (\n        {max}))")),
                format!("actuators.WrenchBox.max.{axis}"),
                format!("{axis}: {bad}"),
            ));
        }
    }
    add(inv(
        "actuators_box_lag",
        Paper,
        with_actuators(format!(
            "WrenchBox(max: ({BOX}),\n        lag_s: Some(-0.1))"
        )),
        "actuators.WrenchBox.lag_s",
        "lag_s: Some(-0.1)",
    ));
    add(inv(
        "actuators_box_slew",
        Paper,
        with_actuators(format!(
            "WrenchBox(max: ({BOX}),\n        slew_per_s: (x_n: 1.0, y_n: 1.0, z_n: 1.0, roll_n_m: 1.0, pitch_n_m: 1.0,\n        yaw_n_m: 0.0))"
        )),
        "actuators.WrenchBox.slew_per_s.yaw_n_m",
        "yaw_n_m: 0.0",
    ));
    add(inv(
        "actuators_thrusters_empty",
        Paper,
        with_actuators("Thrusters(\n        thrusters: [])".into()),
        "actuators.Thrusters.thrusters",
        "thrusters: []",
    ));
    const T_OK: &str =
        "(position_m: (1.0, 0.0, 0.0), direction: (0.0, 1.0, 0.0), min_n: 0.0, max_n: 2.0)";
    const W_OK: &str =
        "axis_weights: (x_n: 0.0, y_n: 1.0, z_n: 0.0, roll_n_m: 0.0, pitch_n_m: 0.0, yaw_n_m: 1.0)";
    for (name, thruster, field, line) in [
        (
            "direction",
            "(position_m: (0.0, 0.0, 0.0),\n        direction: (0.0, 0.5, 0.0), min_n: 0.0, max_n: 1.0)",
            "direction",
            "direction: (0.0, 0.5, 0.0)",
        ),
        (
            "direction_nan",
            "(position_m: (0.0, 0.0, 0.0),\n        direction: (NaN, 1.0, 0.0), min_n: 0.0, max_n: 1.0)",
            "direction",
            "direction: (NaN, 1.0, 0.0)",
        ),
        (
            "range",
            "(position_m: (0.0, 0.0, 0.0), direction: (0.0, 1.0, 0.0), min_n: 1.0,\n        max_n: 1.0)",
            "max_n",
            "max_n: 1.0",
        ),
        (
            "position",
            "(\n        position_m: (inf, 0.0, 0.0), direction: (0.0, 1.0, 0.0), min_n: 0.0, max_n: 1.0)",
            "position_m",
            "position_m: (inf",
        ),
        (
            "lag",
            "(position_m: (0.0, 0.0, 0.0), direction: (0.0, 1.0, 0.0), min_n: 0.0, max_n: 1.0,\n        lag_s: Some(0.0))",
            "lag_s",
            "lag_s: Some(0.0)",
        ),
    ] {
        add(inv(
            format!("actuators_thruster_{name}"),
            Paper,
            with_actuators(format!(
                "Thrusters(thrusters: [{T_OK}, {thruster}],\n        {W_OK})"
            )),
            format!("actuators.Thrusters.thrusters[1].{field}"),
            line,
        ));
    }
    add(inv(
        "actuators_thrusters_unreachable_axis",
        Paper,
        with_actuators(format!(
            "Thrusters(thrusters: [{T_OK}],\n        axis_weights: (x_n: 1.0, y_n: 1.0, z_n: 0.0, roll_n_m: 0.0, pitch_n_m: 0.0, yaw_n_m: 1.0))"
        )),
        "actuators.Thrusters.axis_weights.x_n",
        "axis_weights: (x_n: 1.0",
    ));
    add(inv(
        "actuators_thrusters_regularisation",
        Paper,
        with_actuators(format!(
            "Thrusters(thrusters: [{T_OK}], {W_OK},\n        regularisation: -1.0)"
        )),
        "actuators.Thrusters.regularisation",
        "regularisation: -1.0",
    ));
    add(inv(
        "actuators_need_fixed_step",
        Paper,
        Edit::With(|t| {
            t.replace(
                "    sim: (t_end_s",
                "    actuators: WrenchBox(max: (x_n: 5.0, y_n: 5.0, z_n: 5.0, roll_n_m: 1.0, pitch_n_m: 2.0, yaw_n_m: 2.0)),\n    sim: (t_end_s",
            )
            .replace(
                "integrator: Rk4",
                "integrator: DormandPrince(rtol: 1e-6, atol: 1e-9, max_dt_s: 0.1, min_dt_s: 1e-9)",
            )
        }),
        "sim.integrator",
        "integrator: DormandPrince",
    ));

    // ---- disturbances model.rs `DisturbanceModel::validate` --------------
    add(inv(
        "dist_sinusoid_amplitude",
        Paper,
        rep("amplitude: 0.2", "amplitude: NaN"),
        "disturbances[0].BodySinusoid.amplitude",
        "amplitude: NaN",
    ));
    add(inv(
        "dist_sinusoid_omega",
        Paper,
        rep("omega_rad_s: 0.031415926535897934", "omega_rad_s: inf"),
        "disturbances[0].BodySinusoid.omega_rad_s",
        "omega_rad_s: inf",
    ));
    add(inv(
        "dist_sinusoid_phase",
        Paper,
        rep("phase_rad: 0.0),", "phase_rad: -inf),"),
        "disturbances[0].BodySinusoid.phase_rad",
        "phase_rad: -inf",
    ));
    let sinusoid = "phase_rad: 0.0),";
    for i in 0..6 {
        let tuple = tuple_with(&zeros, i, non_finite(i));
        add(inv(
            format!("dist_constant_body_wrench_{i}"),
            Paper,
            rep(
                sinusoid,
                format!("{sinusoid}\n        ConstantBody(wrench: {tuple}),"),
            ),
            format!("disturbances[1].ConstantBody.wrench[{i}]"),
            "ConstantBody(wrench:",
        ));
    }
    for i in 0..3 {
        let tuple = tuple_with(&zeros[..3], i, non_finite(i));
        add(inv(
            format!("dist_constant_earth_force_{i}"),
            Paper,
            rep(
                sinusoid,
                format!(
                    "{sinusoid}\n        ConstantBody(wrench: (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)),\n        ConstantEarthForce(force_n: {tuple}),"
                ),
            ),
            format!("disturbances[2].ConstantEarthForce.force_n[{i}]"),
            "ConstantEarthForce(force_n:",
        ));
    }
    let sigma = ["0.56", "0.56", "0.3"];
    for (i, bad) in ["-0.1", "NaN", "inf"].iter().enumerate() {
        let t = tuple_with(&sigma, i, bad);
        add(inv(
            format!("gust_sigma_{i}"),
            Helix,
            rep("sigma_m_s: (0.56, 0.56, 0.3)", format!("sigma_m_s: {t}")),
            format!("disturbances[0].DrydenGust.sigma_m_s[{i}]"),
            format!("sigma_m_s: {t}"),
        ));
    }
    let scale = ["236.0", "236.0", "50.0"];
    for (i, bad) in ["0.0", "-236.0", "NaN"].iter().enumerate() {
        let t = tuple_with(&scale, i, bad);
        add(inv(
            format!("gust_length_scale_{i}"),
            Helix,
            rep(
                "length_scale_m: (236.0, 236.0, 50.0)",
                format!("length_scale_m: {t}"),
            ),
            format!("disturbances[0].DrydenGust.length_scale_m[{i}]"),
            format!("length_scale_m: {t}"),
        ));
    }
    for (k, bad) in ["0.0", "-2.0", "inf"].iter().enumerate() {
        add(inv(
            format!("gust_airspeed_{k}"),
            Helix,
            rep("airspeed_m_s: 2.0", format!("airspeed_m_s: {bad}")),
            "disturbances[0].DrydenGust.airspeed_m_s",
            format!("airspeed_m_s: {bad}"),
        ));
    }
    for (k, bad) in ["0", "4097", "18446744073709551615"].iter().enumerate() {
        add(inv(
            format!("gust_n_components_{k}"),
            Helix,
            rep("n_components: 64", format!("n_components: {bad}")),
            "disturbances[0].DrydenGust.n_components",
            format!("n_components: {bad}"),
        ));
    }
    let force = ["2.0", "6.0", "6.0"];
    for (i, bad) in ["-2.0", "NaN", "inf"].iter().enumerate() {
        let t = tuple_with(&force, i, bad);
        add(inv(
            format!("gust_force_per_m_s_{i}"),
            Helix,
            rep(
                "force_per_m_s: (2.0, 6.0, 6.0)",
                format!("force_per_m_s: {t}"),
            ),
            format!("disturbances[0].DrydenGust.force_per_m_s[{i}]"),
            format!("force_per_m_s: {t}"),
        ));
    }
    add(inv(
        "gust_azimuth",
        Helix,
        rep("seed: 7,", "seed: 7, azimuth_rad: NaN,"),
        "disturbances[0].DrydenGust.azimuth_rad",
        "azimuth_rad: NaN",
    ));
    // Winds: air, not wrenches, with the same checks and their own names.
    for i in 0..3 {
        let tuple = tuple_with(&zeros[..3], i, non_finite(i));
        add(inv(
            format!("steady_wind_{i}"),
            Paper,
            rep(
                sinusoid,
                format!("{sinusoid}\n        SteadyWind(velocity_m_s: {tuple}),"),
            ),
            format!("disturbances[1].SteadyWind.velocity_m_s[{i}]"),
            "SteadyWind(velocity_m_s:",
        ));
    }
    let wind = |field: &str| {
        format!(
            "{sinusoid}\n        DrydenWind(sigma_m_s: (0.5, 0.5, 0.3), length_scale_m: (200.0, 200.0, 50.0), airspeed_m_s: 3.0, n_components: 32, seed: 1, {field}),"
        )
    };
    add(inv(
        "dryden_wind_azimuth",
        Paper,
        rep(sinusoid, wind("azimuth_rad: NaN")),
        "disturbances[1].DrydenWind.azimuth_rad",
        "DrydenWind(sigma_m_s:",
    ));
    add(inv(
        "dryden_wind_sigma",
        Paper,
        rep(
            sinusoid,
            wind("azimuth_rad: 0.0")
                .replace("sigma_m_s: (0.5, 0.5, 0.3)", "sigma_m_s: (0.5, -0.5, 0.3)"),
        ),
        "disturbances[1].DrydenWind.sigma_m_s[1]",
        "DrydenWind(sigma_m_s:",
    ));
    // A wind moves the air: force gains are refused where they are read,
    // and a gust without them too.
    add(parse(
        "dryden_wind_with_force",
        Paper,
        rep(sinusoid, wind("force_per_m_s: (1.0, 1.0, 1.0)")),
        "DrydenWind(sigma_m_s:",
    ));
    add(parse(
        "dryden_gust_without_force",
        Paper,
        rep(
            sinusoid,
            wind("azimuth_rad: 0.0").replace("DrydenWind(", "DrydenGust("),
        ),
        "DrydenGust(sigma_m_s:",
    ));

    // ---- disturbances dispersion.rs `Distribution` / `Dispersion` --------
    for (k, bad) in ["1.0", "-0.01", "NaN", "inf"].iter().enumerate() {
        add(inv(
            format!("dispersion_half_width_{k}"),
            Paper,
            rep("half_width: 0.15", format!("half_width: {bad}")),
            "dispersion.distribution.Uniform.half_width",
            format!("half_width: {bad}"),
        ));
    }
    for (k, bad) in ["0.0", "-0.05", "NaN"].iter().enumerate() {
        add(inv(
            format!("dispersion_sigma_{k}"),
            Helix,
            rep("sigma: 0.05", format!("sigma: {bad}")),
            "dispersion.distribution.TruncatedNormal.sigma",
            format!("sigma: {bad}"),
        ));
    }
    for (k, bad) in ["0.0", "1.0", "-0.15", "inf"].iter().enumerate() {
        add(inv(
            format!("dispersion_bound_{k}"),
            Helix,
            rep("bound: 0.15", format!("bound: {bad}")),
            "dispersion.distribution.TruncatedNormal.bound",
            format!("bound: {bad}"),
        ));
    }
    add(inv(
        "dispersion_duplicate_param",
        Paper,
        rep(
            "Uniform(half_width: 0.15))",
            "Uniform(half_width: 0.15),\n        params: [m_kg, i_z_kg_m2, m_kg])",
        ),
        "dispersion.params[2]",
        "params: [m_kg, i_z_kg_m2, m_kg]",
    ));

    // ---- scenario.rs `sim_settings` and run.rs `IntegratorConfig`,
    //      `Bounds` -------------------------------------------------------
    for (k, bad) in ["0.0", "-0.001", "NaN", "inf"].iter().enumerate() {
        add(inv(
            format!("sim_dt_{k}"),
            Paper,
            rep("dt_s: 0.001", format!("dt_s: {bad}")),
            "sim.dt_s",
            format!("dt_s: {bad}"),
        ));
    }
    for (k, bad) in ["400.0005", "0.0", "-400.0", "NaN", "inf", "1e13", "0.0004"]
        .iter()
        .enumerate()
    {
        add(inv(
            format!("sim_t_end_{k}"),
            Paper,
            rep("t_end_s: 400.0", format!("t_end_s: {bad}")),
            "sim.t_end_s",
            format!("t_end_s: {bad}"),
        ));
    }
    for (k, bad) in ["0.0505", "-0.05", "NaN", "inf"].iter().enumerate() {
        add(inv(
            format!("sim_log_interval_{k}"),
            Paper,
            rep("log_interval_s: 0.05", format!("log_interval_s: {bad}")),
            "sim.log_interval_s",
            format!("log_interval_s: {bad}"),
        ));
    }
    // The default log interval (0.05 s) is not a whole number of steps of
    // 0.003 s: the field is not written, so the error points at `sim`.
    add(inv(
        "sim_log_interval_default",
        Paper,
        rep(
            "t_end_s: 400.0, dt_s: 0.001, integrator: Rk4, log_interval_s: 0.05",
            "t_end_s: 399.0, dt_s: 0.003, integrator: Rk4",
        ),
        "sim.log_interval_s",
        "sim: (t_end_s: 399.0",
    ));
    for (k, bad) in ["0.0015", "0.0", "-0.01", "NaN", "inf", "0.0004"]
        .iter()
        .enumerate()
    {
        add(inv(
            format!("sim_zoh_control_dt_{k}"),
            Paper,
            rep(
                "integrator: Rk4",
                format!("integrator: ZohRk4(control_dt_s: {bad})"),
            ),
            "sim.integrator.control_dt_s",
            format!("control_dt_s: {bad}"),
        ));
    }
    for (name, dp, field) in [
        (
            "rtol_zero",
            "rtol: 0.0, atol: 1e-9, max_dt_s: 0.1, min_dt_s: 1e-6",
            "rtol",
        ),
        (
            "rtol_nan",
            "rtol: NaN, atol: 1e-9, max_dt_s: 0.1, min_dt_s: 1e-6",
            "rtol",
        ),
        (
            "atol_negative",
            "rtol: 1e-6, atol: -1e-9, max_dt_s: 0.1, min_dt_s: 1e-6",
            "atol",
        ),
        (
            "max_dt_inf",
            "rtol: 1e-6, atol: 1e-9, max_dt_s: inf, min_dt_s: 1e-6",
            "max_dt_s",
        ),
        (
            "max_dt_zero",
            "rtol: 1e-6, atol: 1e-9, max_dt_s: 0.0, min_dt_s: 1e-6",
            "max_dt_s",
        ),
        (
            "min_dt_zero",
            "rtol: 1e-6, atol: 1e-9, max_dt_s: 0.1, min_dt_s: 0.0",
            "min_dt_s",
        ),
        (
            "min_dt_above_max",
            "rtol: 1e-6, atol: 1e-9, max_dt_s: 0.1, min_dt_s: 0.2",
            "min_dt_s",
        ),
    ] {
        add(inv(
            format!("sim_dopri_{name}"),
            Paper,
            rep(
                "integrator: Rk4,",
                format!("integrator: DormandPrince(\n        {dp},\n    ),"),
            ),
            format!("sim.integrator.{field}"),
            dp,
        ));
    }
    for (field, bad) in [
        ("max_position_error_m", "0.0"),
        ("max_position_error_m", "NaN"),
        ("max_speed_m_s", "-1.0"),
        ("max_speed_m_s", "NaN"),
        ("max_rate_rad_s", "0.0"),
        ("max_rate_rad_s", "-inf"),
    ] {
        let to = format!("{field}: {bad}");
        add(inv(
            format!("sim_bounds_{field}_{bad}"),
            Paper,
            rep(
                "log_interval_s: 0.05)",
                format!("log_interval_s: 0.05,\n        bounds: ({to}))"),
            ),
            format!("sim.bounds.{field}"),
            to,
        ));
    }

    // ---- run.rs `MetricsConfig::validate` --------------------------------
    for (field, good, bad) in [
        ("position_tol_m", "0.01", "0.0"),
        ("position_tol_m", "0.01", "NaN"),
        ("position_tol_m", "0.01", "inf"),
        ("attitude_tol_rad", "0.001", "-0.001"),
        ("attitude_tol_rad", "0.001", "NaN"),
    ] {
        let to = format!("{field}: {bad}");
        add(inv(
            format!("metrics_{field}_{bad}"),
            Paper,
            rep(format!("{field}: {good}"), to.clone()),
            format!("metrics.{field}"),
            to,
        ));
    }

    // ---- error.rs `FieldPath::locate`: RON text that is not code --------
    // A raw string and a nested block comment that contain `sim: (dt_s:`:
    // the location must still be the real `dt_s`.
    add(inv(
        "locate_skips_raw_string",
        Paper,
        Edit::With(|t| {
            t.replace(
                "description: \"NTSMC vs TS-NTSMC",
                "description: r#\"see \"sim: (dt_s: 0.001)\" below\"#, // \"NTSMC vs TS-NTSMC",
            )
            .replace("dt_s: 0.001,", "dt_s: -0.001,")
        }),
        "sim.dt_s",
        "dt_s: -0.001",
    ));
    add(inv(
        "locate_skips_nested_comment",
        Paper,
        Edit::With(|t| {
            t.replace(
                "    sim: (t_end_s: 400.0, dt_s: 0.001,",
                "    /* was /* 1 ms */ sim: (dt_s: 0.001) */\n    sim: (t_end_s: 400.0, dt_s: -0.001,",
            )
        }),
        "sim.dt_s",
        "dt_s: -0.001",
    ));

    // ---- scenario.rs `prepare`: controllers, labels ----------------------
    add(inv(
        "controllers_empty",
        Paper,
        Edit::With(empty_controllers),
        "controllers",
        "controllers: []",
    ));
    for (k, bad) in [
        "",
        "summary.json",
        "has space",
        "a/b",
        "ntsmc\u{e9}",
        "aaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaa",
    ]
    .iter()
    .enumerate()
    {
        let to = format!("label: \"{bad}\"");
        add(inv(
            format!("label_bad_{k}"),
            Paper,
            rep("label: \"ts-ntsmc-30\"", to.clone()),
            "controllers[2].label",
            to,
        ));
    }
    add(inv(
        "label_duplicate",
        Paper,
        rep("label: \"ts-ntsmc-30\"", "label: \"ntsmc\""),
        "controllers[2].label",
        "label: \"ntsmc\"",
    ));
    // A non-ASCII character before the key on the same line: the column
    // counts characters, as RON's own positions do.
    add(inv(
        "column_after_non_ascii",
        Paper,
        Edit::With(|t| {
            t.replace(
                "display: \"NTSMC\",",
                "display: \"NTSMC \u{e9}\", paper_convergence_s: -1.0,",
            )
            .replace("paper_convergence_s: 338.12,", "")
        }),
        "controllers[0].paper_convergence_s",
        "\"NTSMC \u{e9}\", paper_convergence_s",
    ));
    for (k, bad) in ["0.0", "-20.0", "NaN", "inf"].iter().enumerate() {
        add(inv(
            format!("paper_convergence_{k}"),
            Paper,
            rep(
                "paper_convergence_s: 20.0",
                format!("paper_convergence_s: {bad}"),
            ),
            "controllers[1].paper_convergence_s",
            format!("paper_convergence_s: {bad}"),
        ));
    }

    // ---- controllers dob.rs, scenario.rs `prepare`: the observer --------
    for (k, bad) in ["0.0", "-2.0", "NaN", "inf", "1e5"].iter().enumerate() {
        add(inv(
            format!("dob_bandwidth_{k}"),
            Paper,
            rep(
                "paper_convergence_s: 20.0,",
                format!(
                    "paper_convergence_s: 20.0,\n            disturbance_observer: (bandwidth_rad_s: {bad}),"
                ),
            ),
            "controllers[1].disturbance_observer.bandwidth_rad_s",
            format!("bandwidth_rad_s: {bad}"),
        ));
    }
    // A discrete update: the paper's continuous Rk4 has no period for it.
    add(inv(
        "dob_without_a_hold",
        Paper,
        rep(
            "paper_convergence_s: 30.0,",
            "paper_convergence_s: 30.0,\n            disturbance_observer: (bandwidth_rad_s: 2.0),",
        ),
        "controllers[2].disturbance_observer",
        "disturbance_observer: (bandwidth_rad_s: 2.0)",
    ));
    add(parse(
        "dob_unknown_field",
        Paper,
        rep(
            "paper_convergence_s: 30.0,",
            "paper_convergence_s: 30.0,\n            disturbance_observer: (bandwidth: 2.0),",
        ),
        "bandwidth: 2.0",
    ));

    // ---- controllers super_twisting.rs, sliding-manifolds super_twisting.rs
    // The NTSMC's line becomes a super-twisting law, one line per field.
    let ntsmc_line = "law: Ntsmc(c: (2.0, 2.0, 2.0, 2.0, 2.0, 2.0), a: 5, b: 3, kappa: 2.7876),";
    let sta = |surface: &str, bound: &str, k1: &str, gain: &str| {
        format!(
            "law: SuperTwisting(\n                surface: {surface},\n                bound: {bound},\n                k1: {k1},{gain}\n            ),"
        )
    };
    let ts_surface = "TimeSpecified(t_s: 20.0, lambda1: (2.0, 2.0, 2.0, 5.0, 5.0, 5.0), lambda2: (1.0, 1.0, 1.0, 1.0, 1.0, 1.0))";
    let good_bound = "(0.05, 0.05, 0.05, 0.02, 0.02, 0.02)";
    let good_k1 = "(1.0, 1.0, 1.0, 0.6, 0.6, 0.6)";
    for (name, surface, bound, k1, gain, field, line_has) in [
        (
            "sta_k1_too_small",
            ts_surface,
            good_bound,
            "(1.0, 1.0, 1.0, 0.6, 0.2, 0.6)",
            "",
            "k1[4]",
            "k1: (",
        ),
        (
            "sta_bound_negative",
            ts_surface,
            "(0.05, 0.05, -0.05, 0.02, 0.02, 0.02)",
            good_k1,
            "",
            "bound[2]",
            "bound: (",
        ),
        (
            "sta_bound_nan",
            ts_surface,
            "(NaN, 0.05, 0.05, 0.02, 0.02, 0.02)",
            good_k1,
            "",
            "bound[0]",
            "bound: (",
        ),
        (
            "sta_input_gain_reversed",
            ts_surface,
            good_bound,
            good_k1,
            "\n                input_gain: (1.2, 1.0),",
            "input_gain",
            "input_gain: (",
        ),
        (
            "sta_surface_t_s_zero",
            "TimeSpecified(t_s: 0.0, lambda1: (2.0, 2.0, 2.0, 5.0, 5.0, 5.0), lambda2: (1.0, 1.0, 1.0, 1.0, 1.0, 1.0))",
            good_bound,
            good_k1,
            "",
            "surface.t_s",
            "t_s: 0.0",
        ),
        (
            "sta_surface_lambda_negative",
            "Linear(lambda: (0.2, 0.2, 0.2, -0.5, 0.5, 0.5))",
            good_bound,
            good_k1,
            "",
            "surface.lambda[3]",
            "lambda: (",
        ),
    ] {
        add(inv(
            name,
            Paper,
            rep(ntsmc_line, sta(surface, bound, k1, gain)),
            format!("controllers[0].law.{field}"),
            line_has,
        ));
    }
    // Valid gains, but a sampled law on the paper's continuous Rk4.
    add(inv(
        "sta_without_a_hold",
        Paper,
        rep(ntsmc_line, sta(ts_surface, good_bound, good_k1, "")),
        "controllers[0].law",
        "law: SuperTwisting(",
    ));
    add(parse(
        "sta_unknown_surface",
        Paper,
        rep(
            ntsmc_line,
            sta(
                "Ntsm(c: (2.0, 2.0, 2.0, 2.0, 2.0, 2.0))",
                good_bound,
                good_k1,
                "",
            ),
        ),
        "surface: Ntsm(",
    ));
    add(parse(
        "sta_unknown_field",
        Paper,
        rep(
            ntsmc_line,
            sta(
                ts_surface,
                good_bound,
                good_k1,
                "\n                k2: (1.0, 1.0, 1.0, 1.0, 1.0, 1.0),",
            ),
        ),
        "k2: (",
    ));

    // ---- controllers mpc.rs ----------------------------------------------
    let mpc = |horizon: &str, step: &str, q: &str, r: &str, extra: &str| {
        format!(
            "law: Mpc(\n                horizon: {horizon},\n                step_s: {step},\n                q_eta: {q},\n                q_velocity: (10.0, 10.0, 10.0, 10.0, 10.0, 10.0),\n                r_wrench: {r},{extra}\n            ),"
        )
    };
    let good_q = "(100.0, 100.0, 100.0, 1000.0, 1000.0, 1000.0)";
    let good_r = "(0.1, 0.1, 0.1, 1.0, 1.0, 1.0)";
    for (name, law, field, line_has) in [
        (
            "mpc_horizon_zero",
            mpc("0", "0.05", good_q, good_r, ""),
            "horizon",
            "horizon: 0",
        ),
        (
            "mpc_horizon_beyond_the_run",
            mpc("50", "10.0", good_q, good_r, ""),
            "horizon",
            "horizon: 50",
        ),
        (
            "mpc_too_many_decisions",
            mpc("81", "0.05", good_q, good_r, ""),
            "horizon",
            "horizon: 81",
        ),
        (
            "mpc_step_negative",
            mpc("20", "-0.05", good_q, good_r, ""),
            "step_s",
            "step_s: -0.05",
        ),
        (
            "mpc_weight_nan",
            mpc(
                "20",
                "0.05",
                "(NaN, 100.0, 100.0, 1000.0, 1000.0, 1000.0)",
                good_r,
                "",
            ),
            "q_eta[0]",
            "q_eta: (",
        ),
        (
            "mpc_wrench_weight_zero",
            mpc("20", "0.05", good_q, "(0.1, 0.1, 0.1, 1.0, 0.0, 1.0)", ""),
            "r_wrench[4]",
            "r_wrench: (",
        ),
        (
            "mpc_terminal_negative",
            mpc(
                "20",
                "0.05",
                good_q,
                good_r,
                "\n                terminal: -1.0,",
            ),
            "terminal",
            "terminal: -1.0",
        ),
    ] {
        add(inv(
            name,
            Paper,
            rep(ntsmc_line, law),
            format!("controllers[0].law.{field}"),
            line_has,
        ));
    }
    add(inv(
        "mpc_without_a_hold",
        Paper,
        rep(ntsmc_line, mpc("20", "0.05", good_q, good_r, "")),
        "controllers[0].law",
        "law: Mpc(",
    ));
    add(parse(
        "mpc_horizon_negative",
        Paper,
        rep(ntsmc_line, mpc("-1", "0.05", good_q, good_r, "")),
        "horizon: -1",
    ));
    add(parse(
        "mpc_unknown_field",
        Paper,
        rep(
            ntsmc_line,
            mpc("20", "0.05", good_q, good_r, "\n                horizn: 3,"),
        ),
        "horizn: 3",
    ));

    // ---- controllers ntsmc.rs, sliding-manifolds ntsm.rs / power.rs ------
    for (name, ab, field) in [
        ("a_even", "a: 4, b: 3", "a"),
        ("a_zero", "a: 0, b: 3", "a"),
        ("b_even", "a: 5, b: 4", "b"),
        ("b_zero", "a: 5, b: 0", "b"),
        ("ratio_above_2", "a: 7, b: 3", "a/b"),
        ("ratio_2_exactly", "a: 3, b: 1", "a/b"),
        ("ratio_1", "a: 3, b: 3", "a/b"),
        ("ratio_below_1", "a: 3, b: 5", "a/b"),
        ("ratio_huge", "a: 4294967295, b: 1", "a/b"),
    ] {
        add(inv(
            format!("ntsmc_{name}"),
            Paper,
            rep("a: 5, b: 3", ab),
            format!("controllers[0].law.{field}"),
            ab,
        ));
    }
    let twos = ["2.0"; 6];
    for i in 0..6 {
        let bad = ["0.0", "-2.0", "NaN", "inf", "-0.0", "-inf"][i];
        let t = tuple_with(&twos, i, bad);
        add(inv(
            format!("ntsmc_c_{i}"),
            Paper,
            rep("c: (2.0, 2.0, 2.0, 2.0, 2.0, 2.0)", format!("c: {t}")),
            format!("controllers[0].law.c[{i}]"),
            format!("c: {t}"),
        ));
    }
    for (k, bad) in ["0.0", "-2.7876", "NaN", "inf"].iter().enumerate() {
        add(inv(
            format!("ntsmc_kappa_{k}"),
            Paper,
            rep("kappa: 2.7876", format!("kappa: {bad}")),
            "controllers[0].law.kappa",
            format!("kappa: {bad}"),
        ));
    }
    for (k, bad) in ["0.0", "-1e-12", "NaN"].iter().enumerate() {
        add(inv(
            format!("ntsmc_eps_{k}"),
            Paper,
            rep("kappa: 2.7876)", format!("kappa: 2.7876, eps: {bad})")),
            "controllers[0].law.eps",
            format!("eps: {bad}"),
        ));
    }

    // ---- controllers ts_ntsmc.rs, sliding-manifolds time_specified.rs,
    //      switching.rs -----------------------------------------------------
    for (k, bad) in ["0.0", "-1.0", "NaN", "inf", "-0.0"].iter().enumerate() {
        add(inv(
            format!("ts_t_s_{k}"),
            Paper,
            rep("t_s: 20.0", format!("t_s: {bad}")),
            "controllers[1].law.t_s",
            format!("t_s: {bad}"),
        ));
    }
    // t_s so small that t_s² underflows to 0: finite and > 0, but the
    // quintic zeta cannot be built (`run` panics building it).
    add(inv(
        "ts_t_s_underflow",
        Paper,
        rep("t_s: 20.0", "t_s: 1e-300"),
        "controllers[1].law.t_s",
        "t_s: 1e-300",
    ));
    add(inv(
        "ts_t_s_third_controller",
        Paper,
        rep("t_s: 30.0", "t_s: -1.0"),
        "controllers[2].law.t_s",
        "t_s: -1.0",
    ));
    for (k, bad) in ["0.0", "-10.0", "NaN", "inf"].iter().enumerate() {
        add(inv(
            format!("ts_gamma_{k}"),
            Paper,
            rep("gamma: 10.0", format!("gamma: {bad}")),
            "controllers[1].law.gamma",
            format!("t_s: 20.0, gamma: {bad}"),
        ));
    }
    let lambda1 = ["2.0", "2.0", "2.0", "5.0", "5.0", "5.0"];
    let lambda2 = ["0.001", "0.002", "0.002", "0.01", "0.01", "0.01"];
    for (name, values) in [("lambda1", lambda1), ("lambda2", lambda2)] {
        let good = format!("{name}: {}", tuple(&values));
        for i in 0..6 {
            let bad = ["0.0", "-1.0", "NaN", "inf", "-inf", "0.0"][i];
            let to = format!("{name}: {}", tuple_with(&values, i, bad));
            add(inv(
                format!("ts_{name}_{i}"),
                Paper,
                rep(good.clone(), to.clone()),
                format!("controllers[1].law.{name}[{i}]"),
                to,
            ));
        }
        // The same in the third controller (the second occurrence).
        let to = format!("{name}: {}", tuple_with(&values, 4, "NaN"));
        add(inv(
            format!("ts_{name}_third_controller"),
            Paper,
            rep_nth(good, to.clone(), 1),
            format!("controllers[2].law.{name}[4]"),
            to,
        ));
    }
    for (k, bad) in ["-0.0001", "NaN", "inf"].iter().enumerate() {
        add(inv(
            format!("ts_delta_{k}"),
            Helix,
            rep("delta: 0.0001", format!("delta: {bad}")),
            "controllers[1].law.delta",
            format!("delta: {bad}"),
        ));
    }

    // ---- controllers linear_smc.rs, sliding-manifolds linear.rs ----------
    let lambda = ["0.2", "0.2", "0.2", "0.5", "0.5", "0.5"];
    let k_gain = ["0.5"; 6];
    let phi = ["0.05", "0.05", "0.05", "0.02", "0.02", "0.02"];
    for (name, values, bads) in [
        (
            "lambda",
            lambda,
            ["0.0", "-0.2", "NaN", "inf", "-0.0", "0.0"],
        ),
        ("k", k_gain, ["0.0", "-0.5", "NaN", "inf", "0.0", "-inf"]),
        ("phi", phi, ["-0.05", "NaN", "inf", "-0.02", "-inf", "NaN"]),
    ] {
        let good = format!("{name}: {}", tuple(&values));
        for (i, bad) in bads.iter().enumerate() {
            let to = format!("{name}: {}", tuple_with(&values, i, bad));
            add(inv(
                format!("linear_{name}_{i}"),
                Helix,
                rep(good.clone(), to.clone()),
                format!("controllers[2].law.{name}[{i}]"),
                to,
            ));
        }
    }

    // ---- sensors lib.rs `NoisySensors::build`, scenario.rs `prepare` ------
    // A hold at 100 Hz, and the sensors section written before `sim`.
    let with_sensors = |section: &str| {
        rep(
            "    sim: (t_end_s: 400.0, dt_s: 0.001, integrator: Rk4,",
            format!(
                "    sensors: {section},\n    sim: (t_end_s: 400.0, dt_s: 0.001, integrator: ZohRk4(control_dt_s: 0.01),"
            ),
        )
    };
    for (name, section, field, line) in [
        (
            "rate",
            "Noisy(\n        rate_hz: 0.0)",
            "sensors.Noisy.rate_hz",
            "rate_hz: 0.0",
        ),
        (
            "rate_not_whole_steps",
            "Noisy(\n        rate_hz: 300.0)",
            "sensors.Noisy.rate_hz",
            "rate_hz: 300.0",
        ),
        (
            "noise_negative",
            "Noisy(rate_hz: 100.0,\n        position_m: (noise: (0.1, -0.1, 0.1)))",
            "sensors.Noisy.position_m.noise[1]",
            "noise: (0.1, -0.1, 0.1)",
        ),
        (
            "bias_nan",
            "Noisy(rate_hz: 100.0,\n        rate_rad_s: (bias: (0.0, 0.0, NaN)))",
            "sensors.Noisy.rate_rad_s.bias[2]",
            "bias: (0.0, 0.0, NaN)",
        ),
        (
            "tau_zero",
            "Noisy(rate_hz: 100.0,\n        attitude_rad: (bias: (0.1, 0.1, 0.1), bias_tau_s: (0.0, 1.0, 1.0)))",
            "sensors.Noisy.attitude_rad.bias_tau_s[0]",
            "bias_tau_s: (0.0, 1.0, 1.0)",
        ),
        (
            "dispersion",
            "Noisy(rate_hz: 100.0,\n        dispersion: 1.5)",
            "sensors.Noisy.dispersion",
            "dispersion: 1.5",
        ),
        (
            "rate_over_horizon",
            "Noisy(\n        rate_hz: 0.001)",
            "sensors.Noisy.rate_hz",
            "rate_hz: 0.001",
        ),
        (
            "latency_over_horizon",
            "Noisy(rate_hz: 10.0,\n        latency_samples: 5000)",
            "sensors.Noisy.latency_samples",
            "latency_samples: 5000",
        ),
        (
            "kalman_psd",
            "Noisy(rate_hz: 100.0,\n        estimator: Kalman(accel_psd: (1.0, 1.0, 1.0, 1.0, -1.0, 1.0)))",
            "sensors.Noisy.estimator.Kalman.accel_psd[4]",
            "accel_psd: (1.0, 1.0, 1.0, 1.0, -1.0, 1.0)",
        ),
    ] {
        add(inv(
            format!("sensors_{name}"),
            Paper,
            with_sensors(section),
            field,
            line,
        ));
    }
    // Sensors without a hold: the law would be called at RK4's trial states.
    add(inv(
        "sensors_without_a_hold",
        Paper,
        rep(
            "    sim: (t_end_s",
            "    sensors: Noisy(rate_hz: 100.0),\n    sim: (t_end_s",
        ),
        "sim.integrator",
        "integrator: Rk4",
    ));

    // ---- RON level: ScenarioError::Parse ---------------------------------
    add(parse(
        "ron_unknown_field_sim",
        Paper,
        rep("t_end_s: 400.0,", "t_end_s: 400.0, dt_ms: 1.0,"),
        "dt_ms: 1.0",
    ));
    add(parse(
        "ron_unknown_field_airship",
        Paper,
        rep("m_kg: 9.5,", "m_kg: 9.5,\n        mass_kg: 9.5,"),
        "mass_kg: 9.5",
    ));
    add(parse(
        "ron_unknown_field_law",
        Paper,
        rep("kappa: 2.7876)", "kappa: 2.7876, gamma: 1.0)"),
        "law: Ntsmc(",
    ));
    add(parse(
        "ron_duplicate_field",
        Paper,
        rep("m_kg: 9.5,", "m_kg: 9.5,\n        m_kg: 9.5,"),
        "m_kg: 9.5,",
    ));
    add(parse(
        "ron_missing_field_sim",
        Paper,
        rep("t_end_s: 400.0, ", ""),
        "sim: (",
    ));
    add(parse(
        "ron_missing_field_kappa",
        Paper,
        rep(", kappa: 2.7876)", ")"),
        "law: Ntsmc(",
    ));
    // RON reports a missing field at the closing parenthesis of its struct.
    add(parse(
        "ron_missing_field_name",
        Paper,
        Edit::With(|t| {
            let t = t.replace("    name: \"paper\",\n", "");
            let end = t.trim_end().strip_suffix(')').expect("ends with )");
            format!("{end}) // end of the scenario\n")
        }),
        ") // end of the scenario",
    ));
    add(parse_in(
        "ron_wrong_type_a_float",
        Paper,
        rep("a: 5, b: 3", "a: 5.0, b: 3"),
        "a: 5.0, b: 3",
        "controllers[0].law.a",
    ));
    add(parse_in(
        "ron_wrong_type_negative_usize",
        Helix,
        rep("n_components: 64", "n_components: -1"),
        "n_components: -1",
        "disturbances[0].n_components",
    ));
    add(parse_in(
        "ron_wrong_type_string_for_float",
        Paper,
        rep("dt_s: 0.001", "dt_s: \"0.001\""),
        "dt_s: \"0.001\"",
        "sim.dt_s",
    ));
    add(parse_in(
        "ron_wrong_tuple_length",
        Paper,
        rep(
            "c: (2.0, 2.0, 2.0, 2.0, 2.0, 2.0)",
            "c: (2.0, 2.0, 2.0, 2.0, 2.0)",
        ),
        "c: (2.0, 2.0, 2.0, 2.0, 2.0)",
        "controllers[0].law.c[4]",
    ));
    add(parse_in(
        "ron_unknown_variant_integrator",
        Paper,
        rep("integrator: Rk4", "integrator: Euler"),
        "integrator: Euler",
        "sim.integrator",
    ));
    add(parse(
        "ron_unknown_axis",
        Paper,
        rep("axis: Sway", "axis: Sideways"),
        "axis: Sideways",
    ));
    add(parse(
        "ron_unknown_param_id",
        Paper,
        rep("plant: Nominal", "plant: Factors({mass: 1.1})"),
        "plant: Factors({mass: 1.1})",
    ));
    add(parse(
        "ron_unknown_dispersion_param",
        Paper,
        rep(
            "Uniform(half_width: 0.15))",
            "Uniform(half_width: 0.15), params: [m_kg, g0_m_s2])",
        ),
        "params: [m_kg, g0_m_s2]",
    ));
    add(parse(
        "ron_syntax_unclosed",
        Paper,
        rep("kappa: 2.7876)", "kappa: 2.7876"),
        "paper_convergence_s: 338.12",
    ));
    add(parse_in(
        "ron_syntax_bad_number",
        Paper,
        rep("dt_s: 0.001", "dt_s: 0..001"),
        "dt_s: 0..001",
        "sim.dt_s",
    ));
    rows
}

/// The text of a shipped scenario.
fn base_text(base: Base) -> String {
    let file = match base {
        Base::Paper => "scenarios/paper.ron",
        Base::Helix => "scenarios/helix_gusts.ron",
    };
    std::fs::read_to_string(crate::root().join(file)).unwrap()
}

/// `text` with the row's edit, or why the edit cannot apply.
fn apply(edit: &Edit, text: &str) -> Result<String, String> {
    let out = match edit {
        Edit::Replace { from, to, nth } => {
            let Some((at, _)) = text.match_indices(from.as_str()).nth(*nth) else {
                return Err(format!("edit: `{from}` (occurrence {nth}) not found"));
            };
            format!("{}{to}{}", &text[..at], &text[at + from.len()..])
        }
        Edit::With(f) => f(text),
    };
    if out == text {
        return Err("edit: the text did not change".into());
    }
    Ok(out)
}

/// The last key of a field path, where the column must point (`a` for
/// `a/b`); `None` when the path ends with an index.
fn last_key(field: &str) -> Option<&str> {
    if field.ends_with(']') {
        return None;
    }
    let last = field.rsplit('.').next().unwrap_or(field);
    Some(if last == "a/b" { "a" } else { last })
}

/// Where a row's scenario file is said to be.
fn row_path(name: &str) -> PathBuf {
    PathBuf::from(format!("bad-scenarios/{name}.ron"))
}

/// `Scenario::from_ron` on the edited text, a panic turned into an error.
fn load(text: &str, path: &Path) -> Result<Result<Scenario, ScenarioError>, String> {
    catch_unwind(AssertUnwindSafe(|| Scenario::from_ron(text, path))).map_err(|p| {
        let msg = p
            .downcast_ref::<String>()
            .cloned()
            .or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string()))
            .unwrap_or_default();
        format!("panicked: {msg}")
    })
}

/// Checks one row; every problem found, joined with `; `.
fn check(row: &Row) -> Result<(), String> {
    let text = apply(&row.edit, &base_text(row.base))?;
    let path = row_path(&row.name);
    let err = match load(&text, &path)? {
        Ok(_) => return Err("accepted: from_ron returned Ok".into()),
        Err(e) => e,
    };
    let msg = err.to_string();
    if std::env::var_os("VALIDATION_PRINT").is_some() {
        eprintln!("{}: {msg}", row.name);
    }
    let lines: Vec<&str> = text.lines().collect();
    let line_text = |line: usize| lines.get(line.wrapping_sub(1)).copied();
    let mut problems = Vec::new();
    if !msg.starts_with(&path.display().to_string()) {
        problems.push(format!("message: does not start with the path: {msg}"));
    }
    match (&row.expect, &err) {
        (
            Expect::Invalid { field, line_has },
            ScenarioError::Invalid {
                field: got,
                location,
                ..
            },
        ) => {
            if err.field() != Some(field.as_str()) {
                problems.push(format!("field: expected `{field}`, got `{got}`"));
            }
            if !msg.contains(field.as_str()) {
                problems.push(format!("message: does not name `{field}`: {msg}"));
            }
            match *location {
                None => problems.push("location: none".into()),
                Some((line, col)) => match line_text(line) {
                    None => problems.push(format!("location: line {line} is past the end")),
                    Some(l) if !l.contains(line_has.as_str()) => problems.push(format!(
                        "location: line {line} `{}` lacks `{line_has}`",
                        l.trim()
                    )),
                    Some(l) => {
                        let from_col: String = l.chars().skip(col.wrapping_sub(1)).collect();
                        if let Some(key) = last_key(field)
                            && line_has.contains(key)
                            && !from_col.starts_with(key)
                        {
                            problems.push(format!(
                                "column: {col} of line {line} `{}` is not at `{key}`",
                                l.trim()
                            ));
                        }
                    }
                },
            }
        }
        (
            Expect::Parse { line_has, field },
            ScenarioError::Parse {
                line,
                col,
                field: got,
                ..
            },
        ) => {
            if let Some(f) = field
                && got.as_deref() != Some(f.as_str())
            {
                problems.push(format!("parse field: expected `{f}`, got {got:?}"));
            }
            match line_text(*line) {
                None => problems.push(format!("parse location: line {line} is past the end")),
                Some(l) if !l.contains(line_has.as_str()) => problems.push(format!(
                    "parse location: line {line}:{col} `{}` lacks `{line_has}`",
                    l.trim()
                )),
                Some(l) if *col == 0 || *col > l.chars().count() + 1 => problems.push(format!(
                    "parse location: column {col} is outside line {line} `{}`",
                    l.trim()
                )),
                Some(_) => {}
            }
        }
        (Expect::Invalid { .. }, _) => problems.push(format!("kind: expected Invalid, got {msg}")),
        (Expect::Parse { .. }, _) => problems.push(format!("kind: expected Parse, got {msg}")),
    }
    if problems.is_empty() {
        Ok(())
    } else {
        Err(problems.join("; "))
    }
}

#[test]
fn every_validation_branch_rejects_its_bad_input() {
    let rows = table();
    let mut failures = Vec::new();
    let mut names = std::collections::BTreeSet::new();
    for row in &rows {
        if !names.insert(row.name.as_str()) {
            failures.push(format!("{}: the row name is used twice", row.name));
        }
    }
    for (name, _) in KNOWN_BAD {
        if !names.contains(name) {
            failures.push(format!("{name}: in KNOWN_BAD but not in the table"));
        }
    }
    // Silence the default hook while rows run, so a panicking branch shows
    // once, in the report.
    let hook = std::panic::take_hook();
    std::panic::set_hook(Box::new(|_| {}));
    let results: Vec<_> = rows.iter().map(|r| (r, check(r))).collect();
    std::panic::set_hook(hook);
    for (row, result) in results {
        let known = KNOWN_BAD.iter().find(|(n, _)| *n == row.name);
        match (result, known) {
            (Ok(()), None) => {}
            (Err(p), None) => failures.push(format!("{}: {p}", row.name)),
            (Ok(()), Some(_)) => failures.push(format!(
                "{}: passes now; remove it from KNOWN_BAD",
                row.name
            )),
            (Err(p), Some((_, recorded))) if p.contains(recorded) => {
                if std::env::var_os("VALIDATION_PRINT").is_some() {
                    eprintln!("known bad {}: {p}", row.name);
                }
            }
            (Err(p), Some((_, recorded))) => failures.push(format!(
                "{}: fails differently from KNOWN_BAD (`{recorded}`): {p}",
                row.name
            )),
        }
    }
    assert!(
        failures.is_empty(),
        "{} of {} rows failed:\n{}",
        failures.len(),
        rows.len(),
        failures.join("\n")
    );
}

/// The CLI gives the same message for a sample of rows: exit code 2,
/// nothing on stdout, `error: ` and the library's message on stderr.
#[test]
fn check_command_reports_table_rows_with_exit_code_2() {
    const SAMPLE: [&str; 5] = [
        "airship_m_kg_2",
        "ts_t_s_0",
        "gust_n_components_0",
        "dispersion_duplicate_param",
        "ron_unknown_field_sim",
    ];
    let dir = crate::temp_dir("validation-cli");
    let rows = table();
    let mut failures = Vec::new();
    for name in SAMPLE {
        let row = rows.iter().find(|r| r.name == name).expect(name);
        let text = apply(&row.edit, &base_text(row.base)).unwrap();
        let file = dir.join(format!("{name}.ron"));
        std::fs::write(&file, &text).unwrap();
        let expected = match Scenario::from_ron(&text, &file) {
            Ok(_) => {
                failures.push(format!("{name}: accepted by from_ron"));
                continue;
            }
            Err(e) => format!("error: {e}\n"),
        };
        let o = Command::new(env!("CARGO_BIN_EXE_airship-sim"))
            .args(["check", file.to_str().unwrap()])
            .current_dir(crate::root())
            .output()
            .expect("airship-sim runs");
        let stderr = String::from_utf8_lossy(&o.stderr);
        if o.status.code() != Some(2) {
            failures.push(format!("{name}: exit {:?}: {stderr}", o.status.code()));
        }
        if !o.stdout.is_empty() {
            failures.push(format!(
                "{name}: stdout not empty: {}",
                String::from_utf8_lossy(&o.stdout)
            ));
        }
        if stderr != expected {
            failures.push(format!(
                "{name}: stderr differs from from_ron's message:\n  got      {stderr}  expected {expected}"
            ));
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}
