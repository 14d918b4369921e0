//! The floor and the contact a plant is given (a robot file's `[contact]` table): the floor's
//! μ and slip speed, the traction law, load transfer, the friction ellipse, the motor's current
//! limit and inductance, gravity and the edges' smoothing; with the table of their ranges.

use omnitrack_core::ParamError;
use omnitrack_core::contact::SlipLaw;
use omnitrack_core::error::{Domain, check};

/// The floor and the contact, beyond the robot's own parameters: a robot file's `[contact]`
/// table, read straight into this type (its field names are the keys). `floor_mu`,
/// `slip_speed_m_s` and `cog_height_m` are required; the rest default to [`Default`]'s values.
#[derive(Debug, Clone, Copy, PartialEq, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SlipParams {
    /// Floor friction coefficient μ, [0, 10].
    pub floor_mu: f64,
    /// Traction law shape.
    #[serde(default = "defaults::slip_law")]
    pub slip_law: SlipLaw,
    /// Characteristic slip speed v_s, m/s, (0, 10]: the traction reaches tanh(1) = 76 % of μN
    /// at this slip.
    pub slip_speed_m_s: f64,
    /// Height of the centre of gravity above the floor, m, [0, 10].
    pub cog_height_m: f64,
    /// Lag of the load transfer behind the acceleration, s, (0, 1].
    #[serde(default = "defaults::load_transfer_time_constant_s")]
    pub load_transfer_time_constant_s: f64,
    /// Ratio of the friction ellipse's roller-direction axis to its hub-direction axis, (0, 10].
    #[serde(default = "defaults::roller_grip_ratio")]
    pub roller_grip_ratio: f64,
    /// Armature inductance L_a, H, [0, 1]; 0: quasi-static current (eq. 9).
    #[serde(default = "defaults::armature_inductance_h")]
    pub armature_inductance_h: f64,
    /// Driver current limit, A, (0, +∞]; infinite for none.
    #[serde(default = "defaults::current_limit_a")]
    pub current_limit_a: f64,
    /// Gravity, m/s², (0, 100].
    #[serde(default = "defaults::gravity_m_s2")]
    pub gravity_m_s2: f64,
    /// Height over which an obstacle's first-contact kink is rounded, m, (0, 0.01].
    #[serde(default = "defaults::edge_smoothing_m")]
    pub edge_smoothing_m: f64,
}

/// Serde's defaults for [`SlipParams`]'s optional keys: [`SlipParams::default`]'s values.
mod defaults {
    use super::{SlipLaw, SlipParams};

    macro_rules! from_default {
        ($($field:ident: $ty:ty),* $(,)?) => {
            $(pub fn $field() -> $ty {
                SlipParams::default().$field
            })*
        };
    }

    from_default!(
        slip_law: SlipLaw,
        load_transfer_time_constant_s: f64,
        roller_grip_ratio: f64,
        armature_inductance_h: f64,
        current_limit_a: f64,
        gravity_m_s2: f64,
        edge_smoothing_m: f64,
    );
}

/// The values of `configs/robots/paper.toml`'s `[contact]` table (not the paper's: it has none).
impl Default for SlipParams {
    fn default() -> Self {
        Self {
            floor_mu: 1.5,
            slip_law: SlipLaw::Tanh,
            slip_speed_m_s: 0.05,
            cog_height_m: 0.12,
            load_transfer_time_constant_s: 0.02,
            roller_grip_ratio: 1.0,
            armature_inductance_h: 0.0,
            current_limit_a: f64::INFINITY,
            gravity_m_s2: 9.81,
            edge_smoothing_m: 1e-3,
        }
    }
}

impl SlipParams {
    /// What a slip-aware controller believes of this floor and contact: its μ to start from,
    /// the load transfer, the friction ellipse and the traction law; slip flagged past
    /// `slip_threshold_m_s`, μ estimated online if `estimate_mu`.
    pub fn traction_model(&self, slip_threshold_m_s: f64, estimate_mu: bool) -> omnitrack_core::TractionModel<f64> {
        omnitrack_core::TractionModel {
            floor_mu: self.floor_mu.max(1e-3),
            cog_height_m: self.cog_height_m,
            gravity_m_s2: self.gravity_m_s2,
            roller_grip_ratio: self.roller_grip_ratio,
            slip_threshold_m_s,
            slip_speed_m_s: self.slip_speed_m_s,
            slip_law: self.slip_law,
            estimate_mu,
        }
    }

    /// Every number with its unit and allowed range: the one table [`SlipParams::validate`]
    /// checks and the robot file's key table is made from. `current_limit_a` may also be
    /// infinite (no limit).
    pub fn fields(&self) -> [(&'static str, f64, &'static str, Domain); 9] {
        use Domain::{Closed, Positive};
        [
            ("floor_mu", self.floor_mu, "", Closed { min: 0.0, max: 10.0 }),
            ("slip_speed_m_s", self.slip_speed_m_s, "m/s", Closed { min: 1e-6, max: 10.0 }),
            ("cog_height_m", self.cog_height_m, "m", Closed { min: 0.0, max: 10.0 }),
            ("load_transfer_time_constant_s", self.load_transfer_time_constant_s, "s", Closed { min: 1e-5, max: 1.0 }),
            ("roller_grip_ratio", self.roller_grip_ratio, "", Closed { min: 1e-3, max: 10.0 }),
            ("armature_inductance_h", self.armature_inductance_h, "H", Closed { min: 0.0, max: 1.0 }),
            ("current_limit_a", self.current_limit_a, "A", Positive),
            ("gravity_m_s2", self.gravity_m_s2, "m/s^2", Closed { min: 1e-3, max: 100.0 }),
            ("edge_smoothing_m", self.edge_smoothing_m, "m", Closed { min: 1e-6, max: 0.01 }),
        ]
    }

    /// Checks every field against its domain ([`SlipParams::fields`]).
    pub fn validate(&self) -> Result<(), ParamError> {
        for (field, value, unit, domain) in self.fields() {
            if field == "current_limit_a" && value == f64::INFINITY {
                continue;
            }
            check(field, value, unit, domain)?;
        }
        Ok(())
    }
}
