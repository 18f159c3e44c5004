//! Wheels, axles, degrees of freedom and the `Corners<T>` container: the one place the
//! orderings FL, FR, RL, RR and heave, roll, pitch, FL, FR, RL, RR are defined.

use serde::{Deserialize, Serialize};
use std::ops::{Index, IndexMut};

/// A wheel (corner) of the car, in ridesim's fixed order FL, FR, RL, RR.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Wheel {
    /// Front left.
    FL,
    /// Front right.
    FR,
    /// Rear left.
    RL,
    /// Rear right.
    RR,
}

impl Wheel {
    /// All wheels in ridesim order.
    pub const ALL: [Wheel; 4] = [Wheel::FL, Wheel::FR, Wheel::RL, Wheel::RR];

    /// Position of the wheel in `Corners<T>` (0..4).
    pub const fn index(self) -> usize {
        self as usize
    }

    /// Lower-case key used in JSON, CSV and topic names (`fl`, `fr`, `rl`, `rr`).
    pub const fn key(self) -> &'static str {
        match self {
            Wheel::FL => "fl",
            Wheel::FR => "fr",
            Wheel::RL => "rl",
            Wheel::RR => "rr",
        }
    }

    /// The axle this wheel is on.
    pub const fn axle(self) -> Axle {
        match self {
            Wheel::FL | Wheel::FR => Axle::Front,
            Wheel::RL | Wheel::RR => Axle::Rear,
        }
    }

    /// The side of the car (ISO 8855: left is +y).
    pub const fn side(self) -> Side {
        match self {
            Wheel::FL | Wheel::RL => Side::Left,
            Wheel::FR | Wheel::RR => Side::Right,
        }
    }

    /// The wheel's hop degree of freedom.
    pub const fn dof(self) -> Dof {
        match self {
            Wheel::FL => Dof::WheelFL,
            Wheel::FR => Dof::WheelFR,
            Wheel::RL => Dof::WheelRL,
            Wheel::RR => Dof::WheelRR,
        }
    }
}

/// Front or rear axle.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Axle {
    /// Front axle (x = +a1 from the CG).
    Front,
    /// Rear axle (x = −a2 from the CG).
    Rear,
}

impl Axle {
    /// Both axles, front first.
    pub const ALL: [Axle; 2] = [Axle::Front, Axle::Rear];

    /// The (left, right) wheels of this axle.
    pub const fn wheels(self) -> (Wheel, Wheel) {
        match self {
            Axle::Front => (Wheel::FL, Wheel::FR),
            Axle::Rear => (Wheel::RL, Wheel::RR),
        }
    }
}

/// Left or right side of the car.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Side {
    /// Left (+y).
    Left,
    /// Right (−y).
    Right,
}

/// A degree of freedom of the 7-DOF model, in the order of the coordinate vector
/// q = [heave, roll, pitch, FL, FR, RL, RR].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Dof {
    /// Body heave z at the CG, m, positive up.
    Heave,
    /// Body roll φ about +x, rad, positive = left side up.
    Roll,
    /// Body pitch θ about +y, rad, positive = nose down.
    Pitch,
    /// Front-left wheel vertical displacement, m, up.
    #[serde(rename = "fl")]
    WheelFL,
    /// Front-right wheel vertical displacement, m, up.
    #[serde(rename = "fr")]
    WheelFR,
    /// Rear-left wheel vertical displacement, m, up.
    #[serde(rename = "rl")]
    WheelRL,
    /// Rear-right wheel vertical displacement, m, up.
    #[serde(rename = "rr")]
    WheelRR,
}

impl Dof {
    /// Number of degrees of freedom.
    pub const COUNT: usize = 7;
    /// All DOFs in coordinate order.
    pub const ALL: [Dof; 7] = [
        Dof::Heave,
        Dof::Roll,
        Dof::Pitch,
        Dof::WheelFL,
        Dof::WheelFR,
        Dof::WheelRL,
        Dof::WheelRR,
    ];
    /// The three body DOFs.
    pub const BODY: [Dof; 3] = [Dof::Heave, Dof::Roll, Dof::Pitch];

    /// Index into the coordinate vector q.
    pub const fn index(self) -> usize {
        self as usize
    }

    /// Key used in JSON and CSV (`heave`, `roll`, `pitch`, `fl`, `fr`, `rl`, `rr`).
    pub const fn key(self) -> &'static str {
        match self {
            Dof::Heave => "heave",
            Dof::Roll => "roll",
            Dof::Pitch => "pitch",
            Dof::WheelFL => "fl",
            Dof::WheelFR => "fr",
            Dof::WheelRL => "rl",
            Dof::WheelRR => "rr",
        }
    }

    /// The SI unit of this coordinate (`m` or `rad`).
    pub const fn unit(self) -> &'static str {
        match self {
            Dof::Roll | Dof::Pitch => "rad",
            _ => "m",
        }
    }
}

/// One value per wheel, indexed by [`Wheel`] (never by a bare number).
#[derive(Clone, Copy, Debug, PartialEq, Default, Serialize, Deserialize)]
pub struct Corners<T>(pub [T; 4]);

impl<T> Corners<T> {
    /// Builds the four values from a function of the wheel.
    #[inline]
    pub fn from_fn(mut f: impl FnMut(Wheel) -> T) -> Self {
        Corners([f(Wheel::FL), f(Wheel::FR), f(Wheel::RL), f(Wheel::RR)])
    }

    /// Maps each value, keeping the wheel order.
    #[inline]
    pub fn map<U>(&self, mut f: impl FnMut(Wheel, &T) -> U) -> Corners<U> {
        Corners::from_fn(|w| f(w, &self[w]))
    }

    /// Iterates (wheel, value) in ridesim order.
    pub fn iter(&self) -> impl Iterator<Item = (Wheel, &T)> {
        Wheel::ALL.into_iter().zip(self.0.iter())
    }
}

impl<T> Index<Wheel> for Corners<T> {
    type Output = T;
    #[inline]
    fn index(&self, w: Wheel) -> &T {
        &self.0[w.index()]
    }
}

impl<T> IndexMut<Wheel> for Corners<T> {
    #[inline]
    fn index_mut(&mut self, w: Wheel) -> &mut T {
        &mut self.0[w.index()]
    }
}

/// Road input under one wheel at one instant: height and its time derivative.
#[derive(Clone, Copy, Debug, PartialEq, Default, Serialize, Deserialize)]
pub struct WheelInput {
    /// Road height under the tire contact point, m (ISO 8855 z up).
    pub z_m: f64,
    /// Time rate of the road height seen by the moving wheel, m/s (= speed · slope).
    pub zdot_m_per_s: f64,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn orders_are_consistent() {
        for (i, w) in Wheel::ALL.iter().enumerate() {
            assert_eq!(w.index(), i);
            assert_eq!(w.dof().index(), 3 + i);
        }
        for (i, d) in Dof::ALL.iter().enumerate() {
            assert_eq!(d.index(), i);
        }
        assert_eq!(Wheel::RL.axle(), Axle::Rear);
        assert_eq!(Wheel::RL.side(), Side::Left);
        let c = Corners::from_fn(|w| w.key());
        assert_eq!(c[Wheel::RR], "rr");
    }
}
