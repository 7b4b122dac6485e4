//! The parameters a fit may move, named as a scenario writes them
//! (`m_kg`, `buoyancy_ratio`, `damping.linear[2]`, `aero.drag[1]`), with
//! their physical bounds.
//!
//! A fit is asked for by names or groups, each optionally with its own
//! bounds: `masses,added_masses,buoyancy_ratio=0.9..1.0,aero`. Groups:
//! `masses` (`m_kg`), `added_masses` (`m_u_kg` .. `i_r_kg_m2`),
//! `inertias` (the three principal ones and the three products),
//! `buoyancy` (`buoyancy_ratio` and the centre of buoyancy), `cg` (the CG's
//! offset from the body origin), `damping` (the twelve coefficients) and
//! `aero` (every coefficient of the base's loads), and `wind`.
//!
//! The steady wind the flights were flown in (`wind_m_s[0]`, `[1]`, `[2]`:
//! north, east, down, m/s; the group `wind` is the two horizontal ones, a
//! room's slow air drift) is not the airship's: its base value is the sum
//! of the base scenario's `SteadyWind`s, the output error fits it (the
//! equation error, in still air, does not see it), and
//! [`FitParam::get`] and [`FitParam::set`] leave it out
//! ([`wind_of`] reads it).

use airship_model::AirshipParams;

use crate::IdentifyError;

/// Where a parameter lives in [`AirshipParams`].
#[derive(Clone, Copy, Debug, PartialEq)]
enum Slot {
    /// An index into [`FIELDS`].
    Field(usize),
    Aero(usize),
    /// A component of the steady wind, `[north, east, down]`.
    Wind(usize),
}

/// The names of the steady wind's components.
pub const WIND_NAMES: [&str; 3] = ["wind_m_s[0]", "wind_m_s[1]", "wind_m_s[2]"];

/// One fitted parameter: its name, where it lives, and its bounds.
#[derive(Clone, Debug, PartialEq)]
pub struct FitParam {
    /// Its name as a scenario writes it (`m_kg`, `aero.drag[1]`).
    pub name: String,
    slot: Slot,
    /// Lower bound (may be `-inf`).
    pub lo: f64,
    /// Upper bound (may be `+inf`).
    pub hi: f64,
}

/// How a field may range physically: what [`AirshipParams::validate`]
/// accepts.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Sign {
    /// `> 0`: the fit keeps it at or above a thousandth of its base value.
    Positive,
    /// `>= 0`.
    NonNegative,
    /// Any finite value.
    Free,
}

type Field = (&'static str, fn(&mut AirshipParams) -> &mut f64, Sign);

/// Every scalar field of the airship a fit may move.
const FIELDS: [Field; 32] = [
    ("m_kg", |p| &mut p.m_kg, Sign::Positive),
    ("m_u_kg", |p| &mut p.m_u_kg, Sign::NonNegative),
    ("m_v_kg", |p| &mut p.m_v_kg, Sign::NonNegative),
    ("m_w_kg", |p| &mut p.m_w_kg, Sign::NonNegative),
    ("i_p_kg_m2", |p| &mut p.i_p_kg_m2, Sign::NonNegative),
    ("i_q_kg_m2", |p| &mut p.i_q_kg_m2, Sign::NonNegative),
    ("i_r_kg_m2", |p| &mut p.i_r_kg_m2, Sign::NonNegative),
    ("i_x_kg_m2", |p| &mut p.i_x_kg_m2, Sign::Positive),
    ("i_y_kg_m2", |p| &mut p.i_y_kg_m2, Sign::Positive),
    ("i_z_kg_m2", |p| &mut p.i_z_kg_m2, Sign::Positive),
    ("i_xy_kg_m2", |p| &mut p.i_xy_kg_m2, Sign::Free),
    ("i_xz_kg_m2", |p| &mut p.i_xz_kg_m2, Sign::Free),
    ("i_yz_kg_m2", |p| &mut p.i_yz_kg_m2, Sign::Free),
    (
        "buoyancy_ratio",
        |p| &mut p.buoyancy_ratio,
        Sign::NonNegative,
    ),
    ("x_c_m", |p| &mut p.x_c_m, Sign::Free),
    ("y_c_m", |p| &mut p.y_c_m, Sign::Free),
    ("z_c_m", |p| &mut p.z_c_m, Sign::Free),
    ("x_g_m", |p| &mut p.x_g_m, Sign::Free),
    ("y_g_m", |p| &mut p.y_g_m, Sign::Free),
    ("z_g_m", |p| &mut p.z_g_m, Sign::Free),
    (
        "damping.linear[0]",
        |p| &mut p.damping.linear[0],
        Sign::NonNegative,
    ),
    (
        "damping.linear[1]",
        |p| &mut p.damping.linear[1],
        Sign::NonNegative,
    ),
    (
        "damping.linear[2]",
        |p| &mut p.damping.linear[2],
        Sign::NonNegative,
    ),
    (
        "damping.linear[3]",
        |p| &mut p.damping.linear[3],
        Sign::NonNegative,
    ),
    (
        "damping.linear[4]",
        |p| &mut p.damping.linear[4],
        Sign::NonNegative,
    ),
    (
        "damping.linear[5]",
        |p| &mut p.damping.linear[5],
        Sign::NonNegative,
    ),
    (
        "damping.quadratic[0]",
        |p| &mut p.damping.quadratic[0],
        Sign::NonNegative,
    ),
    (
        "damping.quadratic[1]",
        |p| &mut p.damping.quadratic[1],
        Sign::NonNegative,
    ),
    (
        "damping.quadratic[2]",
        |p| &mut p.damping.quadratic[2],
        Sign::NonNegative,
    ),
    (
        "damping.quadratic[3]",
        |p| &mut p.damping.quadratic[3],
        Sign::NonNegative,
    ),
    (
        "damping.quadratic[4]",
        |p| &mut p.damping.quadratic[4],
        Sign::NonNegative,
    ),
    (
        "damping.quadratic[5]",
        |p| &mut p.damping.quadratic[5],
        Sign::NonNegative,
    ),
];

/// The groups a fit may name, and their members (by the fields' names;
/// `damping` is every `damping.*` field, `aero` every coefficient of the
/// base's loads).
pub const GROUPS: [(&str, &[&str]); 8] = [
    ("masses", &["m_kg"]),
    (
        "added_masses",
        &[
            "m_u_kg",
            "m_v_kg",
            "m_w_kg",
            "i_p_kg_m2",
            "i_q_kg_m2",
            "i_r_kg_m2",
        ],
    ),
    (
        "inertias",
        &[
            "i_x_kg_m2",
            "i_y_kg_m2",
            "i_z_kg_m2",
            "i_xy_kg_m2",
            "i_xz_kg_m2",
            "i_yz_kg_m2",
        ],
    ),
    ("buoyancy", &["buoyancy_ratio", "x_c_m", "y_c_m", "z_c_m"]),
    ("cg", &["x_g_m", "y_g_m", "z_g_m"]),
    ("damping", &[]),
    ("aero", &[]),
    ("wind", &["wind_m_s[0]", "wind_m_s[1]"]),
];

impl FitParam {
    /// Whether it is physically a magnitude (a mass, a principal inertia,
    /// an added mass, a damping, the buoyancy ratio: never negative)
    /// rather than a signed quantity (a product of inertia, a centre, a
    /// load coefficient).
    pub fn is_magnitude(&self) -> bool {
        match self.slot {
            Slot::Field(i) => FIELDS[i].2 != Sign::Free,
            Slot::Aero(_) | Slot::Wind(_) => false,
        }
    }

    /// Its value in `p` (NaN for a wind component: not the airship's).
    pub fn get(&self, p: &AirshipParams) -> f64 {
        match self.slot {
            Slot::Field(i) => {
                let mut c = *p;
                *(FIELDS[i].1)(&mut c)
            }
            Slot::Aero(j) => p.aero.as_ref().map_or(f64::NAN, |a| a.coefficients()[j]),
            Slot::Wind(_) => f64::NAN,
        }
    }

    /// Sets its value in `p` (not validated; nothing for a wind component).
    pub fn set(&self, p: &mut AirshipParams, value: f64) {
        match self.slot {
            Slot::Wind(_) => {}
            Slot::Field(i) => *(FIELDS[i].1)(p) = value,
            Slot::Aero(j) => {
                if let Some(a) = p.aero.as_mut() {
                    let mut c = a.coefficients();
                    c[j] = value;
                    a.set_coefficients(&c);
                }
            }
        }
    }

    /// The aerodynamic coefficient's index in [`airship_model::AeroLoads::coefficients`]'
    /// order, if it is one.
    pub fn aero_index(&self) -> Option<usize> {
        match self.slot {
            Slot::Aero(j) => Some(j),
            Slot::Field(_) | Slot::Wind(_) => None,
        }
    }

    /// The wind's component (0 north, 1 east, 2 down), if it is one.
    pub fn wind_axis(&self) -> Option<usize> {
        match self.slot {
            Slot::Wind(i) => Some(i),
            _ => None,
        }
    }

    /// `value` within the bounds.
    pub fn clamp(&self, value: f64) -> f64 {
        value.max(self.lo).min(self.hi)
    }
}

/// The parameters of `params`, with every value set from `values` (in
/// `fit`'s order).
pub fn with_values(base: &AirshipParams, fit: &[FitParam], values: &[f64]) -> AirshipParams {
    let mut p = *base;
    for (f, &v) in fit.iter().zip(values) {
        f.set(&mut p, v);
    }
    p
}

/// The values of `fit` in `params` (a wind component NaN: [`values_in`]).
pub fn values(params: &AirshipParams, fit: &[FitParam]) -> Vec<f64> {
    fit.iter().map(|f| f.get(params)).collect()
}

/// The values of `fit` for the airship `params` in the wind `wind_m_s`.
pub fn values_in(params: &AirshipParams, wind_m_s: [f64; 3], fit: &[FitParam]) -> Vec<f64> {
    fit.iter()
        .map(|f| f.wind_axis().map_or_else(|| f.get(params), |i| wind_m_s[i]))
        .collect()
}

/// The wind `base_m_s` with the wind components of `fit` set from
/// `values` (in `fit`'s order).
pub fn wind_of(base_m_s: [f64; 3], fit: &[FitParam], values: &[f64]) -> [f64; 3] {
    let mut w = base_m_s;
    for (f, &v) in fit.iter().zip(values) {
        if let Some(i) = f.wind_axis() {
            w[i] = v;
        }
    }
    w
}

fn bad(spec: &str, reason: impl Into<String>) -> IdentifyError {
    IdentifyError::InvalidArgument {
        arg: "--fit",
        value: spec.to_string(),
        reason: reason.into(),
    }
}

/// Where `name` lives and how it may range; the message lists the names
/// when it is none of them.
fn lookup(name: &str, aero_names: &[String]) -> Result<(Slot, Sign), String> {
    if let Some(i) = FIELDS.iter().position(|f| f.0 == name) {
        Ok((Slot::Field(i), FIELDS[i].2))
    } else if let Some(i) = WIND_NAMES.iter().position(|n| *n == name) {
        Ok((Slot::Wind(i), Sign::Free))
    } else if let Some(j) = aero_names.iter().position(|n| n == name) {
        Ok((Slot::Aero(j), Sign::Free))
    } else if name.starts_with("aero.") {
        Err(if aero_names.is_empty() {
            "the base airship has no aerodynamic loads (`aero`)".to_string()
        } else {
            format!(
                "`{name}` is not a coefficient of the base's loads ({})",
                aero_names.join(", ")
            )
        })
    } else {
        let groups: Vec<&str> = GROUPS.iter().map(|g| g.0).collect();
        Err(format!(
            "`{name}` is not a parameter; names: {}, {}; groups: {}",
            FIELDS.iter().map(|f| f.0).collect::<Vec<_>>().join(", "),
            WIND_NAMES.join(", "),
            groups.join(", ")
        ))
    }
}

/// The one parameter `name` of `base` (no group, no bounds: a per-flight
/// constant's name), or why it is none.
pub fn named(name: &str, base: &AirshipParams) -> Result<FitParam, String> {
    let aero_names = base
        .aero
        .as_ref()
        .map(|a| a.coefficient_names())
        .unwrap_or_default();
    let (slot, _) = lookup(name, &aero_names).map_err(|e| {
        if GROUPS.iter().any(|g| g.0 == name) {
            format!("`{name}` is a group: a constant names one parameter")
        } else {
            e
        }
    })?;
    if let Slot::Wind(_) = slot {
        return Err(format!(
            "`{name}` is the air's, not the airship's: give a steady wind in the scenario's \
             disturbances, or fit it"
        ));
    }
    Ok(FitParam {
        name: name.to_string(),
        slot,
        lo: f64::NEG_INFINITY,
        hi: f64::INFINITY,
    })
}

/// `base` with every constant of `constants` set (a flight's airship).
pub fn with_constants(base: &AirshipParams, constants: &[(FitParam, f64)]) -> AirshipParams {
    let mut p = *base;
    for (f, v) in constants {
        f.set(&mut p, *v);
    }
    p
}

/// `lo..hi` with either end optional (`0.9..`, `..1`, `0.9..1.0`).
fn parse_bounds(spec: &str, text: &str) -> Result<(f64, f64), IdentifyError> {
    let Some((a, b)) = text.split_once("..") else {
        return Err(bad(spec, format!("bounds `{text}`: write them lo..hi")));
    };
    let num = |s: &str, default: f64| -> Result<f64, IdentifyError> {
        let s = s.trim();
        if s.is_empty() {
            return Ok(default);
        }
        match s.parse::<f64>() {
            Ok(v) if !v.is_nan() => Ok(v),
            _ => Err(bad(spec, format!("bound `{s}` is not a number"))),
        }
    };
    let (lo, hi) = (num(a, f64::NEG_INFINITY)?, num(b, f64::INFINITY)?);
    if lo > hi {
        return Err(bad(
            spec,
            format!("lower bound {lo} is above upper bound {hi}"),
        ));
    }
    Ok((lo, hi))
}

/// The parameters named by `specs` (comma-separated names or groups, each
/// with optional `=lo..hi` bounds that narrow the physical ones), in the
/// order named, each once. A name the base cannot carry (an aerodynamic
/// coefficient when the base has no loads), an unknown name, a parameter
/// named twice and a base value outside its bounds are refused.
pub fn resolve(specs: &[String], base: &AirshipParams) -> Result<Vec<FitParam>, IdentifyError> {
    resolve_in(specs, base, [0.0; 3])
}

/// [`resolve`] for an airship flown in the steady wind `wind_m_s` (the
/// base value of the wind's components).
pub fn resolve_in(
    specs: &[String],
    base: &AirshipParams,
    wind_m_s: [f64; 3],
) -> Result<Vec<FitParam>, IdentifyError> {
    let aero_names = base
        .aero
        .as_ref()
        .map(|a| a.coefficient_names())
        .unwrap_or_default();
    let mut out: Vec<FitParam> = Vec::new();
    for spec in specs.iter().flat_map(|s| s.split(',')) {
        let spec = spec.trim();
        if spec.is_empty() {
            continue;
        }
        let (name, bounds) = match spec.split_once('=') {
            Some((n, b)) => (n.trim(), Some(parse_bounds(spec, b)?)),
            None => (spec, None),
        };
        let members: Vec<String> = match GROUPS.iter().find(|(g, _)| *g == name) {
            Some(("aero", _)) => {
                if aero_names.is_empty() {
                    return Err(bad(
                        spec,
                        "the base airship has no aerodynamic loads (`aero`)",
                    ));
                }
                aero_names.clone()
            }
            Some(("damping", _)) => FIELDS
                .iter()
                .filter(|f| f.0.starts_with("damping."))
                .map(|f| f.0.to_string())
                .collect(),
            Some((_, m)) => m.iter().map(|s| s.to_string()).collect(),
            None => vec![name.to_string()],
        };
        for member in members {
            let (slot, sign) = lookup(&member, &aero_names).map_err(|reason| bad(spec, reason))?;
            if out.iter().any(|p| p.name == member) {
                return Err(bad(spec, format!("`{member}` is named twice")));
            }
            let mut p = FitParam {
                name: member.clone(),
                slot,
                lo: f64::NEG_INFINITY,
                hi: f64::INFINITY,
            };
            let value = p.wind_axis().map_or_else(|| p.get(base), |i| wind_m_s[i]);
            p.lo = match sign {
                Sign::Positive => 1e-3 * value,
                Sign::NonNegative => 0.0,
                Sign::Free => f64::NEG_INFINITY,
            };
            if let Some((lo, hi)) = bounds {
                p.lo = p.lo.max(lo);
                p.hi = hi;
            }
            if p.lo > p.hi {
                return Err(bad(
                    spec,
                    format!(
                        "`{member}` must stay >= {} physically, above the upper bound {}",
                        p.lo, p.hi
                    ),
                ));
            }
            if !(value >= p.lo && value <= p.hi) {
                return Err(bad(
                    spec,
                    format!(
                        "`{member}`'s base value {value} is outside its bounds [{}, {}]",
                        p.lo, p.hi
                    ),
                ));
            }
            out.push(p);
        }
    }
    if out.is_empty() {
        return Err(bad(&specs.join(","), "names no parameter"));
    }
    Ok(out)
}
