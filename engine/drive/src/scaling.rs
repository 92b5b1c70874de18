//! Unit conversion at the drive's edge: newtons -> amperes (the force constant) -> per mille of the
//! drive's rated current (objects 0x6071 / 0x60B2 / 0x6077), and encoder counts -> metres. Read or
//! configured once at start, logged by the adapter, then fixed.

/// The drive's scaling of forces and positions.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Scaling {
    /// Motor force constant Kf (N/A).
    pub force_constant_n_per_a: f64,
    /// The current 1000 per mille stands for (A): the rated (continuous) current, object 0x6075.
    pub rated_current_a: f64,
    /// The current the drive limits at (A): the lower of the drive's and the motor's peak
    /// ratings, object 0x6073 (max current). A command beyond it is not followed.
    pub peak_current_a: f64,
    /// Length of one encoder count (m).
    pub m_per_count: f64,
    /// Velocity unit of 0x606C (m/s per count/s): counts per second here.
    pub m_per_s_per_unit: f64,
}

impl Scaling {
    /// One per mille as force (N): rated current / 1000 x Kf.
    pub fn n_per_per_mille(&self) -> f64 {
        self.rated_current_a * self.force_constant_n_per_a / 1000.0
    }

    /// A force (N) as the nearest per-mille value, saturated to i16, and whether it saturated.
    /// NaN gives 0 and counts as saturated, so it is never silent.
    pub fn per_mille(&self, force_n: f64) -> (i16, bool) {
        if force_n.is_nan() {
            return (0, true);
        }
        let pm = (force_n / self.n_per_per_mille()).round();
        let clamped = pm.clamp(f64::from(i16::MIN), f64::from(i16::MAX));
        (clamped as i16, clamped != pm)
    }

    /// Per mille back to force (N).
    pub fn force_n(&self, per_mille: i16) -> f64 {
        f64::from(per_mille) * self.n_per_per_mille()
    }

    /// Encoder counts to metres.
    pub fn position_m(&self, counts: i32) -> f64 {
        f64::from(counts) * self.m_per_count
    }

    /// Metres to the nearest count.
    pub fn counts(&self, position_m: f64) -> i32 {
        (position_m / self.m_per_count).round() as i32
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn akd() -> Scaling {
        Scaling {
            force_constant_n_per_a: 75.0,
            rated_current_a: 2.0,
            peak_current_a: 6.0,
            m_per_count: 1e-7,
            m_per_s_per_unit: 1e-7,
        }
    }

    /// 1 per mille of 2 A at 75 N/A is 0.15 N; the conversion rounds, saturates and round-trips.
    #[test]
    fn per_mille_rounds_saturates_and_round_trips() {
        let s = akd();
        assert!((s.n_per_per_mille() - 0.15).abs() < 1e-15);
        assert_eq!(s.per_mille(9.463), (63, false));
        assert_eq!(s.per_mille(-0.076), (-1, false));
        assert_eq!(s.per_mille(1e9), (i16::MAX, true));
        assert_eq!(s.per_mille(f64::NAN), (0, true));
        for f in [-100.0, -3.3, 0.0, 0.07, 50.0] {
            let (pm, _) = s.per_mille(f);
            assert!((s.force_n(pm) - f).abs() <= 0.5 * s.n_per_per_mille() + 1e-12);
        }
        assert_eq!(s.counts(s.position_m(-123_456)), -123_456);
    }
}
