//! The one state check of every run and every lane, and its words.

use airship_model::{Kinematics, Real, State, Vec6};
use controllers::RefSample;

use crate::outcome::position_error;
use crate::settings::Bounds;

/// The state checks of a run, per lane, in the order a failure is
/// explained: every component finite; pitch strictly within ±90° (a step's
/// end past it stepped over the singularity); the position error, body
/// speeds and body rates within `b`.
#[inline(always)]
fn state_tests<T: Real>(x: &State<T>, r: &RefSample, b: &Bounds) -> [T::Mask; 5] {
    let mut sum = T::zero();
    for v in x.eta.iter().chain(&x.nu) {
        sum += *v;
    }
    let pitch = x.eta[4].abs().lt(T::splat(std::f64::consts::FRAC_PI_2));
    let position = position_error(x, r).le(T::splat(b.max_position_error_m));
    let (mut speed, mut rate) = (T::Mask::default(), T::Mask::default());
    speed = !speed;
    rate = !rate;
    for i in 0..3 {
        speed = speed & x.nu[i].abs().le(T::splat(b.max_speed_m_s));
        rate = rate & x.nu[3 + i].abs().le(T::splat(b.max_rate_rad_s));
    }
    [sum.is_finite(), pitch, position, speed, rate]
}

/// Per lane, whether `x` is an acceptable state: the one check of every
/// run and every lane ([`explain`] says why a lane fails it).
#[inline(always)]
pub(crate) fn state_ok<T: Real>(x: &State<T>, r: &RefSample, b: &Bounds) -> T::Mask {
    let [finite, pitch, position, speed, rate] = state_tests(x, r, b);
    finite & pitch & position & speed & rate
}

/// Why `x` fails [`state_ok`], in words (`None` if it passes): the first
/// failing test, from the same functions, with the values that failed it.
pub(crate) fn explain(x: &State, r: &RefSample, b: &Bounds) -> Option<String> {
    let [finite, pitch, position, speed, rate] = state_tests(x, r, b);
    if !finite {
        let (name, v) = x.first_non_finite().unwrap_or(("state", f64::NAN));
        return Some(format!("state component `{name}` is not finite ({v})"));
    }
    if !pitch {
        return Some(format!(
            "pitch {:.6} rad passed ±90° between two steps: gimbal lock, the Euler-angle kinematics are singular there",
            x.eta[4]
        ));
    }
    if !position {
        return Some(format!(
            "position error {:.4e} m exceeds bounds.max_position_error_m",
            position_error(x, r)
        ));
    }
    for i in 0..3 {
        if !speed && x.nu[i].abs() > b.max_speed_m_s {
            return Some(format!(
                "body speed {} = {:.4e} m/s exceeds bounds.max_speed_m_s",
                State::NAMES[6 + i],
                x.nu[i]
            ));
        }
        if !rate && x.nu[3 + i].abs() > b.max_rate_rad_s {
            return Some(format!(
                "body rate {} = {:.4e} rad/s exceeds bounds.max_rate_rad_s",
                State::NAMES[9 + i],
                x.nu[3 + i]
            ));
        }
    }
    None
}

/// Why the kinematics refuse lane `l` of `x` (their error message).
pub(crate) fn kinematics_error<T: Real>(x: &State<T>, l: usize) -> String {
    match Kinematics::new(&x.lane(l).eta) {
        Err(e) => e.to_string(),
        Ok(_) => "the kinematics were refused".into(),
    }
}

/// `e = eta - eta_d`.
#[inline(always)]
pub(crate) fn error(x: &State, r: &RefSample) -> Vec6 {
    airship_model::array_from_fn(|i| x.eta[i] - r.eta_d[i])
}
