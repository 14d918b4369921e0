//! A robot as a scenario holds it: its parameters, its wheels (their number known only at run
//! time) and, if its file gives it, its floor.

use omnitrack_core::{DynamicModel, ModelVariant, RobotParams, WheelLayout};

use crate::plant::slipping::SlipParams;
use crate::spec::error::ScenarioError;

/// The wheel counts a scenario may have.
pub const SUPPORTED_WHEEL_COUNTS: core::ops::RangeInclusive<usize> = 3..=8;

/// A robot: parameters and wheel geometry, with the number of wheels known only at run time.
#[derive(Debug, Clone, PartialEq)]
pub struct RobotSpec {
    /// A name for reports.
    pub name: String,
    /// Physical parameters, SI.
    pub params: RobotParams<f64>,
    /// Wheel contact positions, body frame, m.
    pub wheel_positions_m: Vec<[f64; 2]>,
    /// Hub drive directions, body frame (any nonzero length).
    pub drive_directions: Vec<[f64; 2]>,
    /// Floor and contact parameters for the slipping plant, if the robot file gives them.
    pub contact: Option<SlipParams>,
}

impl RobotSpec {
    /// The paper's robot: 4 wheels at 45° + 90°(i−1), L = 0.2125 m.
    pub fn paper() -> Self {
        let lay = WheelLayout::<f64, 4>::symmetric(0.2125, core::f64::consts::FRAC_PI_4).expect("the paper's layout has rank 3");
        Self {
            name: "paper".into(),
            params: RobotParams::paper(),
            wheel_positions_m: lay.positions().iter().map(|p| [p.x, p.y]).collect(),
            drive_directions: lay.drive_directions().iter().map(|d| [d.x, d.y]).collect(),
            contact: Some(SlipParams::default()),
        }
    }

    /// Number of wheels.
    pub fn wheel_count(&self) -> usize {
        self.wheel_positions_m.len()
    }

    /// The wheel layout with `N` wheels (`N` must be [`RobotSpec::wheel_count`]).
    pub fn layout<const N: usize>(&self) -> Result<WheelLayout<f64, N>, ScenarioError> {
        let pos: [[f64; 2]; N] = self.wheel_positions_m.as_slice().try_into().map_err(|_| ScenarioError::WheelCount(self.wheel_count()))?;
        let dir: [[f64; 2]; N] = self.drive_directions.as_slice().try_into().map_err(|_| ScenarioError::WheelCount(self.wheel_count()))?;
        Ok(WheelLayout::new(pos, dir)?)
    }

    /// Whether the wheel layout can move the robot in x, y and rotation (any wheel count).
    pub fn check_layout(&self) -> Result<(), ScenarioError> {
        fn at<const N: usize>(r: &RobotSpec) -> Result<(), ScenarioError> {
            r.layout::<N>().map(|_| ())
        }
        crate::with_wheel_count!(self.wheel_count(), at(self), n => Err(ScenarioError::WheelCount(n)))
    }

    /// The dynamic model of this robot under `variant`.
    pub fn model<const N: usize>(&self, variant: ModelVariant) -> Result<DynamicModel<f64, N>, ScenarioError> {
        Ok(DynamicModel::new(&self.params, &self.layout::<N>()?, variant)?)
    }
}
