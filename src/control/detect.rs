//! Impact and contact detection from the pad contact reports (sec 3.4.1, 3.4.3).
//!
//! - a pad is **in contact** when its total normal force exceeds [`ContactCriteria::force_min`];
//! - a pad is in **full surface contact** when at least three of its contact points carry a
//!   normal force above [`ContactCriteria::point_force_min`] and they are not collinear: the
//!   largest triangle they span covers at least [`ContactCriteria::area_fraction`] of the pad
//!   face (a point or line contact spans no area; a face-on-face contact of the square pad spans
//!   half the face with any three of its four corners).

use crate::interface::PadContact;

/// Thresholds of the contact classification.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ContactCriteria {
    /// Total normal force above which a pad is in contact (N).
    pub force_min: f64,
    /// Normal force above which a contact point counts (N).
    pub point_force_min: f64,
    /// Minimum triangle area spanned by counted points, as a fraction of the pad face area.
    pub area_fraction: f64,
}

impl Default for ContactCriteria {
    fn default() -> Self {
        Self {
            force_min: 0.5,
            point_force_min: 0.05,
            area_fraction: 0.1,
        }
    }
}

impl ContactCriteria {
    pub fn in_contact(&self, c: &PadContact) -> bool {
        c.n_points > 0 && c.normal_force > self.force_min
    }

    /// Full surface contact of a pad of side `side` (m).
    pub fn full_contact(&self, c: &PadContact, side: f64) -> bool {
        if !self.in_contact(c) {
            return false;
        }
        let n = c.n_points.min(c.points.len());
        let mut idx = [0usize; crate::interface::MAX_CONTACT_POINTS];
        let mut k = 0;
        for i in 0..n {
            if c.point_normal_forces[i] > self.point_force_min {
                idx[k] = i;
                k += 1;
            }
        }
        if k < 3 {
            return false;
        }
        let need = self.area_fraction * side * side;
        let mut best: f64 = 0.0;
        for a in 0..k {
            for b in a + 1..k {
                for d in b + 1..k {
                    let (pa, pb, pd) = (c.points[idx[a]], c.points[idx[b]], c.points[idx[d]]);
                    best = best.max(0.5 * (pb - pa).cross(&(pd - pa)).norm());
                }
            }
        }
        best >= need
    }
}
