//! The floor and the contact a plant is given (a robot file's `[contact]` table): the core's
//! [`Contact`] (the floor's μ and slip speed, the traction law, load transfer, the friction
//! ellipse, gravity), which the controller's [`omnitrack_core::TractionModel`] and the planner's
//! [`omnitrack_core::MotionLimits`] contain too, plus what only the plant simulates (the motor's
//! current limit and inductance, the edges' smoothing); with the table of their ranges.

use omnitrack_core::ParamError;
use omnitrack_core::contact::{Contact, SlipLaw};
use omnitrack_core::error::{Domain, check};

/// The floor and the contact, beyond the robot's own parameters: a robot file's `[contact]`
/// table (flat: the contact's keys and the plant's side by side). `floor_mu`, `slip_speed_m_s`
/// and `cog_height_m` are required; the rest default to [`Default`]'s values.
#[derive(Debug, Clone, Copy, PartialEq, serde::Deserialize)]
#[serde(from = "ContactTable")]
pub struct SlipParams {
    /// The floor and the wheels' contact with it: what the controller and the planner are told
    /// of too.
    pub contact: Contact<f64>,
    /// Armature inductance L_a, H, [0, 1]; 0: quasi-static current (eq. 9).
    pub armature_inductance_h: f64,
    /// Driver current limit, A, (0, +∞]; infinite for none.
    pub current_limit_a: f64,
    /// Height over which an obstacle's first-contact kink is rounded, m, (0, 0.01].
    pub edge_smoothing_m: f64,
}

/// `[contact]` as a file writes it: one flat table (serde's `flatten` cannot go with
/// `deny_unknown_fields`).
#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct ContactTable {
    floor_mu: f64,
    #[serde(default = "defaults::slip_law")]
    slip_law: SlipLaw,
    slip_speed_m_s: f64,
    cog_height_m: f64,
    #[serde(default = "defaults::load_transfer_time_constant_s")]
    load_transfer_time_constant_s: f64,
    #[serde(default = "defaults::roller_grip_ratio")]
    roller_grip_ratio: f64,
    #[serde(default = "defaults::armature_inductance_h")]
    armature_inductance_h: f64,
    #[serde(default = "defaults::current_limit_a")]
    current_limit_a: f64,
    #[serde(default = "defaults::gravity_m_s2")]
    gravity_m_s2: f64,
    #[serde(default = "defaults::edge_smoothing_m")]
    edge_smoothing_m: f64,
}

impl From<ContactTable> for SlipParams {
    fn from(t: ContactTable) -> Self {
        SlipParams {
            contact: Contact {
                floor_mu: t.floor_mu,
                slip_law: t.slip_law,
                slip_speed_m_s: t.slip_speed_m_s,
                cog_height_m: t.cog_height_m,
                load_transfer_time_constant_s: t.load_transfer_time_constant_s,
                roller_grip_ratio: t.roller_grip_ratio,
                gravity_m_s2: t.gravity_m_s2,
            },
            armature_inductance_h: t.armature_inductance_h,
            current_limit_a: t.current_limit_a,
            edge_smoothing_m: t.edge_smoothing_m,
        }
    }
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
    macro_rules! from_contact {
        ($($field:ident: $ty:ty),* $(,)?) => {
            $(pub fn $field() -> $ty {
                SlipParams::default().contact.$field
            })*
        };
    }

    from_contact!(slip_law: SlipLaw, load_transfer_time_constant_s: f64, roller_grip_ratio: f64, gravity_m_s2: f64);
    from_default!(armature_inductance_h: f64, current_limit_a: f64, edge_smoothing_m: f64);
}

/// The values of `configs/robots/paper.toml`'s `[contact]` table (not the paper's: it has none).
impl Default for SlipParams {
    fn default() -> Self {
        Self { contact: Contact::paper_floor(), armature_inductance_h: 0.0, current_limit_a: f64::INFINITY, edge_smoothing_m: 1e-3 }
    }
}

impl SlipParams {
    /// What a slip-aware controller believes of this floor and contact: the contact itself;
    /// slip flagged past `slip_threshold_m_s`, μ estimated online if `estimate_mu`.
    pub fn traction_model(&self, slip_threshold_m_s: f64, estimate_mu: bool) -> omnitrack_core::TractionModel<f64> {
        omnitrack_core::TractionModel { contact: self.contact, slip_threshold_m_s, estimate_mu }
    }

    /// Every number with its unit and allowed range: the contact's ([`Contact::fields`]) and
    /// the plant's own, the one table [`SlipParams::validate`] checks and the robot file's key
    /// table is made from. `current_limit_a` may also be infinite (no limit).
    pub fn fields(&self) -> [(&'static str, f64, &'static str, Domain); 9] {
        use Domain::{Closed, Positive};
        // the contact's own six, interleaved with the plant's three in the robot file's order
        let c = self.contact.fields();
        [
            c[0],
            c[1],
            c[2],
            c[3],
            c[4],
            ("armature_inductance_h", self.armature_inductance_h, "H", Closed { min: 0.0, max: 1.0 }),
            ("current_limit_a", self.current_limit_a, "A", Positive),
            c[5],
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
