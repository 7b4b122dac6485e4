//! The disturbance of a closed loop, lane by lane: one run's, the same for
//! every lane of a group ([`Same`]), or each lane its own ([`PerLane`]).

use actuators::MAX_LANES;
use airship_model::{Air, Kinematics, Real, State, Vec6};
use disturbances::{Disturbance, TimeParts};

/// The disturbance of a closed loop, lane by lane.
///
/// A time-only split ([`TimeParts`]) lets the loop compute the disturbance
/// once per distinct stage time for every lane; otherwise it is evaluated
/// at each lane's state.
pub trait LaneDisturbance<T: Real> {
    /// The time-only parts of every lane at `time_s`, when every lane has them.
    fn time_parts(&self, time_s: f64) -> Option<TimeParts<T>>;
    /// The body wrench of every lane at `time_s` and its state.
    fn wrench(&self, time_s: f64, x: &State<T>, kin: &Kinematics<T>) -> Vec6<T>;
    /// The air of every lane at `time_s` (`None`: still air in every lane;
    /// a lane without wind has still air when another has some).
    fn air(&self, time_s: f64) -> Option<Air<T>>;
}

/// No disturbance and still air: a loop's default.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Calm;

impl<T: Real> LaneDisturbance<T> for Calm {
    #[inline(always)]
    fn time_parts(&self, _: f64) -> Option<TimeParts<T>> {
        Some(TimeParts::default())
    }

    #[inline(always)]
    fn wrench(&self, _: f64, _: &State<T>, _: &Kinematics<T>) -> Vec6<T> {
        [T::zero(); 6]
    }

    #[inline(always)]
    fn air(&self, _: f64) -> Option<Air<T>> {
        None
    }
}

/// The same disturbance in every lane: one run, or a group of samples
/// whose disturbances are equal (its time parts are computed once).
#[derive(Clone, Copy, Debug)]
pub struct Same<'a, D: ?Sized>(pub &'a D);

/// Lane `l` disturbed by `lanes[l]` (`T::LANES` of them).
#[derive(Clone, Copy, Debug)]
pub struct PerLane<'a, D> {
    lanes: &'a [&'a D],
    /// Whose time parts every lane shares, if any.
    parts: Option<&'a D>,
}

impl<'a, D> PerLane<'a, D> {
    /// Every lane its own disturbance.
    pub fn new(lanes: &'a [&'a D]) -> Self {
        PerLane { lanes, parts: None }
    }

    /// Every lane its own disturbance, whose time parts are all those of
    /// `parts`: samples whose models differ only in their winds (a
    /// gust's per-sample seed), whose wrench is computed once for the
    /// group while each lane flies its own air. The caller vouches for
    /// the equality; the bits are those of [`PerLane::new`].
    pub fn sharing_parts(parts: &'a D, lanes: &'a [&'a D]) -> Self {
        PerLane {
            lanes,
            parts: Some(parts),
        }
    }
}

/// `f(l)` for every lane, assembled into lane vectors.
#[inline(always)]
fn per_lane<T: Real>(mut f: impl FnMut(usize) -> Vec6) -> Vec6<T> {
    let mut w = [[0.0; 6]; MAX_LANES];
    for (l, wl) in w.iter_mut().enumerate().take(T::LANES) {
        *wl = f(l);
    }
    airship_model::array_from_fn(|i| T::from_fn(|l| w[l][i]))
}

impl<T: Real, D: Disturbance + ?Sized> LaneDisturbance<T> for Same<'_, D> {
    #[inline(always)]
    fn time_parts(&self, time_s: f64) -> Option<TimeParts<T>> {
        self.0.time_parts(time_s).map(|p| TimeParts::splat(&p))
    }

    #[inline(always)]
    fn wrench(&self, time_s: f64, x: &State<T>, kin: &Kinematics<T>) -> Vec6<T> {
        per_lane(|l| self.0.wrench(time_s, &x.lane(l), &kin.lane(l)))
    }

    #[inline(always)]
    fn air(&self, time_s: f64) -> Option<Air<T>> {
        self.0.air(time_s).map(|a| Air::splat(&a))
    }
}

impl<T: Real, D: Disturbance> LaneDisturbance<T> for PerLane<'_, D> {
    #[inline(always)]
    fn time_parts(&self, time_s: f64) -> Option<TimeParts<T>> {
        if let Some(shared) = self.parts {
            return shared.time_parts(time_s).map(|p| TimeParts::splat(&p));
        }
        let mut parts = [TimeParts::default(); MAX_LANES];
        for (p, d) in parts.iter_mut().zip(self.lanes.iter().take(T::LANES)) {
            *p = d.time_parts(time_s)?;
        }
        Some(TimeParts::from_lanes(&parts[..T::LANES]))
    }

    #[inline(always)]
    fn wrench(&self, time_s: f64, x: &State<T>, kin: &Kinematics<T>) -> Vec6<T> {
        per_lane(|l| self.lanes[l].wrench(time_s, &x.lane(l), &kin.lane(l)))
    }

    #[inline(always)]
    fn air(&self, time_s: f64) -> Option<Air<T>> {
        let mut air = [Air::default(); MAX_LANES];
        let mut any = false;
        for (a, d) in air.iter_mut().zip(self.lanes.iter().take(T::LANES)) {
            if let Some(w) = d.air(time_s) {
                *a = w;
                any = true;
            }
        }
        any.then(|| Air::from_lanes(&air[..T::LANES]))
    }
}
