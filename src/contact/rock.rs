//! Lundberg's bilinear force-penetration law with permanent penetration (Lundberg 1982; the
//! standard 1-D bit-rock interaction of percussive drilling models).
//!
//! With `w` the displacement of the bit's bottom face along +x (into the rock), `w_s` the hole
//! bottom at the start of the blow, `w_max` the deepest point reached in this blow and
//! `w_p = w_max - k1 (w_max - w_s) / k2` the zero of the unloading line:
//!
//! ```text
//! F_b = k1 (w - w_s)   for w > w_max             (loading, fresh rock)
//! F_b = k2 (w - w_p)   for w_p < w <= w_max      (unloading and reloading, k2 >= k1)
//! F_b = 0              for w <= w_p              (no tension)
//! ```
//!
//! The permanent penetration of a blow is `w_p - w_s`; at the next launch the hole bottom
//! advances to `w_p` (fresh rock under the indexed bit), so the depth drilled accumulates blow
//! after blow. A rigid mass `m` arriving at `v` penetrates `v sqrt(m/k1)` at most and
//! `v sqrt(m/k1) (1 - k1/k2)` permanently. Energy: `(1/2) F_b²/k2` is recoverable, the rest of
//! the work done on the rock is dissipated (zero for `k1 = k2`).

use super::spec::RockLaw;

/// Branch of the law.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum RockPiece {
    Open,
    Unloading,
    Loading,
}

/// State of the rock under the bit.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Rock {
    pub k1: f64,
    pub k2: f64,
    /// Initial hole bottom, m.
    pub w_initial: f64,
    /// Hole bottom at the start of this blow, m.
    pub w_s: f64,
    /// Deepest point of this blow, m.
    pub w_max: f64,
    /// Zero of the unloading line, m.
    pub w_p: f64,
}

impl Rock {
    pub(crate) fn new(law: &RockLaw) -> Self {
        Self {
            k1: law.loading_stiffness_n_m,
            k2: law.unloading_stiffness_n_m,
            w_initial: law.gap_m,
            w_s: law.gap_m,
            w_max: law.gap_m,
            w_p: law.gap_m,
        }
    }

    pub(crate) fn piece(&self, w: f64) -> RockPiece {
        if w > self.w_max {
            RockPiece::Loading
        } else if w > self.w_p {
            RockPiece::Unloading
        } else {
            RockPiece::Open
        }
    }

    /// `F = alpha + slope w` on a piece.
    pub(crate) fn affine(&self, p: RockPiece) -> (f64, f64) {
        match p {
            RockPiece::Open => (0.0, 0.0),
            RockPiece::Unloading => (-self.k2 * self.w_p, self.k2),
            RockPiece::Loading => (-self.k1 * self.w_s, self.k1),
        }
    }

    pub(crate) fn force(&self, w: f64) -> f64 {
        let (a, b) = self.affine(self.piece(w));
        a + b * w
    }

    /// Accepts the end-of-step position.
    pub(crate) fn commit(&mut self, w: f64) {
        if w > self.w_max {
            self.w_max = w;
            self.w_p = w - self.k1 * (w - self.w_s) / self.k2;
        }
    }

    /// Starts a new blow on fresh rock: the hole bottom advances to the permanent penetration;
    /// if the bit still presses on the rock, the new loading line passes through the current
    /// force so that the force stays continuous.
    pub(crate) fn new_blow(&mut self, w: f64) {
        let f = self.force(w);
        if f > 0.0 {
            self.w_s = w - f / self.k1;
            self.w_max = w;
            self.w_p = w - f / self.k2;
        } else {
            self.w_s = self.w_p;
            self.w_max = self.w_p;
        }
    }

    /// Recoverable energy stored at force `f`, J.
    pub(crate) fn stored_j(&self, f: f64) -> f64 {
        0.5 * f * f / self.k2
    }

    /// Depth drilled so far (permanent), m.
    pub(crate) fn depth_m(&self) -> f64 {
        self.w_p - self.w_initial
    }
}
