//! Second-order forward-mode derivatives in two variables `(u, v)`.
//!
//! A [`Jet2`] carries a value with its gradient and Hessian with respect to the surface parameters,
//! so that a shape function written in barycentric coordinates (including the rational blends of
//! eq. 4.18) yields exact `∂/∂u, ∂/∂v, ∂²/∂u², ∂²/∂u∂v, ∂²/∂v²` by ordinary arithmetic. The tests in
//! `barycentric.rs` check it against the Jacobians `J_1`, `J_2` of eqs. 4.7–4.9, an independent
//! derivation.

use std::ops::{Add, Mul, Neg, Sub};

/// A value with first and second partial derivatives in `(u, v)`.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Jet2 {
    /// Value.
    pub v: f64,
    /// ∂/∂u.
    pub du: f64,
    /// ∂/∂v.
    pub dv: f64,
    /// ∂²/∂u².
    pub duu: f64,
    /// ∂²/∂u∂v.
    pub duv: f64,
    /// ∂²/∂v².
    pub dvv: f64,
}

impl Jet2 {
    /// A constant (all derivatives zero).
    pub fn constant(v: f64) -> Self {
        Self { v, ..Self::default() }
    }
    /// An affine function `v + du·u + dv·v` evaluated at a point (second derivatives zero).
    pub fn affine(v: f64, du: f64, dv: f64) -> Self {
        Self { v, du, dv, ..Self::default() }
    }
    /// Multiplies every component by `k`.
    pub fn scale(self, k: f64) -> Self {
        Self {
            v: self.v * k,
            du: self.du * k,
            dv: self.dv * k,
            duu: self.duu * k,
            duv: self.duv * k,
            dvv: self.dvv * k,
        }
    }
    /// `1/self`; the caller guarantees `self.v != 0`.
    pub fn recip(self) -> Self {
        let g = self.v;
        let r = 1.0 / g;
        let r2 = r * r;
        let r3 = r2 * r;
        Self {
            v: r,
            du: -self.du * r2,
            dv: -self.dv * r2,
            duu: 2.0 * self.du * self.du * r3 - self.duu * r2,
            duv: 2.0 * self.du * self.dv * r3 - self.duv * r2,
            dvv: 2.0 * self.dv * self.dv * r3 - self.dvv * r2,
        }
    }
    /// Directional derivative `n · ∇` of the value.
    pub fn directional(self, n: [f64; 2]) -> f64 {
        n[0] * self.du + n[1] * self.dv
    }
}

impl Add for Jet2 {
    type Output = Jet2;
    fn add(self, o: Jet2) -> Jet2 {
        Jet2 {
            v: self.v + o.v,
            du: self.du + o.du,
            dv: self.dv + o.dv,
            duu: self.duu + o.duu,
            duv: self.duv + o.duv,
            dvv: self.dvv + o.dvv,
        }
    }
}

impl Sub for Jet2 {
    type Output = Jet2;
    fn sub(self, o: Jet2) -> Jet2 {
        self + (-o)
    }
}

impl Neg for Jet2 {
    type Output = Jet2;
    fn neg(self) -> Jet2 {
        self.scale(-1.0)
    }
}

impl Mul for Jet2 {
    type Output = Jet2;
    fn mul(self, o: Jet2) -> Jet2 {
        Jet2 {
            v: self.v * o.v,
            du: self.du * o.v + self.v * o.du,
            dv: self.dv * o.v + self.v * o.dv,
            duu: self.duu * o.v + 2.0 * self.du * o.du + self.v * o.duu,
            duv: self.duv * o.v + self.du * o.dv + self.dv * o.du + self.v * o.duv,
            dvv: self.dvv * o.v + 2.0 * self.dv * o.dv + self.v * o.dvv,
        }
    }
}

impl Mul<f64> for Jet2 {
    type Output = Jet2;
    fn mul(self, k: f64) -> Jet2 {
        self.scale(k)
    }
}

impl Add<f64> for Jet2 {
    type Output = Jet2;
    fn add(self, k: f64) -> Jet2 {
        Jet2 { v: self.v + k, ..self }
    }
}
