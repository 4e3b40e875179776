//! Propulsion power of a rotary-wing UAV in level flight at airspeed V (Zeng, Xu and Zhang,
//! "Energy Minimization for Wireless Communication With Rotary-Wing UAV", IEEE Trans. Wireless
//! Commun. 18(4), 2019, eq. (12)):
//!
//! P(V) = P0 (1 + 3V²/U_tip²) + Pi (√(1 + V⁴/(4 v0⁴)) − V²/(2 v0²))^½ + ½ d0 ρ s A V³
//!
//! blade profile, induced and parasite power. No wind: airspeed is ground speed.

/// The model's parameters (the hardware profile's `propulsion`, with its source there).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PropulsionModel {
    /// Blade profile power in hover, W.
    pub blade_profile_w: f64,
    /// Induced power in hover, W.
    pub induced_w: f64,
    /// Rotor blade tip speed, m/s.
    pub tip_speed_m_s: f64,
    /// Mean rotor induced velocity in hover, m/s.
    pub induced_velocity_m_s: f64,
    /// Fuselage drag ratio d0, rotor solidity s, air density ρ (kg/m³), rotor disc area A (m²).
    pub fuselage_drag_ratio: f64,
    pub rotor_solidity: f64,
    pub air_density_kg_m3: f64,
    pub rotor_disc_area_m2: f64,
}

impl PropulsionModel {
    /// Power at airspeed `v` m/s, W.
    pub fn power_w(&self, v: f64) -> f64 {
        let (v2, v0_2) = (v * v, self.induced_velocity_m_s * self.induced_velocity_m_s);
        let blade = self.blade_profile_w * (1.0 + 3.0 * v2 / (self.tip_speed_m_s * self.tip_speed_m_s));
        let induced = self.induced_w * ((1.0 + v2 * v2 / (4.0 * v0_2 * v0_2)).sqrt() - v2 / (2.0 * v0_2)).max(0.0).sqrt();
        let parasite = 0.5 * self.fuselage_drag_ratio * self.air_density_kg_m3 * self.rotor_solidity * self.rotor_disc_area_m2 * v2 * v;
        blade + induced + parasite
    }

    /// The most it draws at any airspeed up to `max_v` m/s, W (bounded by hover plus the
    /// blade and parasite terms at `max_v`: the induced term falls with speed).
    pub fn most_w(&self, max_v: f64) -> f64 {
        self.power_w(max_v).max(self.power_w(0.0)) + self.induced_w
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Zeng et al.'s own parameters (their Table I): W = 20 N, ρ = 1.225, s = 0.05, A = 0.503,
    /// giving P0 = 79.86 W, Pi = 88.63 W, U_tip = 120, v0 = 4.03, d0 = 0.6.
    fn zeng() -> PropulsionModel {
        PropulsionModel {
            blade_profile_w: 79.86,
            induced_w: 88.63,
            tip_speed_m_s: 120.0,
            induced_velocity_m_s: 4.03,
            fuselage_drag_ratio: 0.6,
            rotor_solidity: 0.05,
            air_density_kg_m3: 1.225,
            rotor_disc_area_m2: 0.503,
        }
    }

    #[test]
    fn hover_draws_blade_profile_plus_induced_power() {
        assert!((zeng().power_w(0.0) - (79.86 + 88.63)).abs() < 1e-9);
    }

    /// Their Fig. 2: 168.5 W in hover, falling to a minimum of about 126 W near 10 m/s, then
    /// rising steeply (parasite power), past hover again between 15 and 20 m/s.
    #[test]
    fn power_falls_to_a_minimum_then_rises_past_hover() {
        let m = zeng();
        let hover = m.power_w(0.0);
        let (v_min, p_min) =
            (0..400).map(|k| f64::from(k) * 0.1).map(|v| (v, m.power_w(v))).fold((0.0, f64::INFINITY), |a, b| if b.1 < a.1 { b } else { a });
        assert!((8.0..13.0).contains(&v_min) && p_min < 0.8 * hover, "{v_min} m/s, {p_min} W");
        assert!((p_min - 126.0).abs() < 1.0, "{p_min}");
        assert!(m.power_w(15.0) < hover && m.power_w(20.0) > hover);
        for v in [0.0, 2.0, 5.0, 12.0, 30.0] {
            assert!(m.most_w(v) >= (0..=100).map(|k| m.power_w(v * f64::from(k) / 100.0)).fold(0.0, f64::max));
        }
    }
}
