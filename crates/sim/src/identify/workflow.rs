//! The whole identification of a robot from its logs, as `omnitrack identify` runs it: the
//! traction test and the fit, each refining the other until the floor's μ settles.

use super::{Identified, IdentifyError, IdentifyOptions, Physical, PhysicalError, Traction, identify, physical, traction};
use crate::record::measurements::MeasurementLog;
use crate::spec::robot::RobotSpec;

/// What [`identify_robot`] found.
#[derive(Debug, Clone, PartialEq)]
pub struct Identification {
    /// The fitted model.
    pub identified: Identified,
    /// The physical parameters (only with the mass given).
    pub physical: Option<Physical>,
    /// The traction test, with the fitted drive.
    pub traction: Option<Traction>,
    /// When no wheel broke away: the floor's μ the fit assumed (the guess's `[contact]`
    /// floor_mu, or the traction test's lower bound if higher).
    pub assumed_mu: Option<f64>,
}

/// Why [`identify_robot`] failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum IdentifyRobotError {
    /// The fit.
    #[error(transparent)]
    Identify(#[from] IdentifyError),
    /// The physical parameters (with the mass given).
    #[error(transparent)]
    Physical(#[from] PhysicalError),
}

/// Identifies `guess`'s robot from `logs`, the mass fixed at `mass_kg` if given (else the
/// guess's; the matrices do not depend on it, the physical parameters do).
///
/// The traction test runs first with the guess's drive. With the floor's μ found, the fit
/// follows the slip law at that μ and leaves out the windows past the grip; the traction test
/// is redone with the fitted drive until μ settles (within 0.5 %, at most five fits). When no
/// wheel breaks away the test gives a lower bound only: the fit then assumes the guess's
/// `[contact]` floor_mu, or the bound if higher, and with neither takes the creep linear. (A
/// linear creep with nothing left out for grip takes a symmetric slip for creep: 10–13 % off on
/// the shipped experiment at μ 1.5 cut before its traction test.)
pub fn identify_robot(guess: &RobotSpec, logs: &[MeasurementLog], mass_kg: Option<f64>) -> Result<Identification, IdentifyRobotError> {
    let fit_mass = mass_kg.unwrap_or(guess.params.mass);
    let opts = IdentifyOptions { mass_kg: Some(fit_mass), ..IdentifyOptions::default() };
    // without a fixed mass the physical parameters only serve the traction test: a fit they
    // cannot reproduce is then not an error
    let physical_of = |id: &Identified| match physical(id, guess, fit_mass) {
        Ok(p) => Ok(Some(p)),
        Err(e) if mass_kg.is_some() => Err(e),
        Err(_) => Ok(None),
    };
    let mut test = traction(logs, guess, &Physical::of_guess(guess, fit_mass))?;
    let (mut id, mut phys, mut used_mu) = (None, None, None::<f64>);
    for _ in 0..5 {
        let Some(mu) = test.as_ref().filter(|t| t.broke_away).map(|t| t.mu) else { break };
        if used_mu.is_some_and(|u| (mu / u - 1.0).abs() < 0.005) {
            break;
        }
        let fitted = identify(guess, logs, IdentifyOptions { floor_mu: Some(mu), ..opts })?;
        used_mu = Some(mu);
        phys = physical_of(&fitted)?;
        id = Some(fitted);
        if let Some(p) = &phys {
            test = traction(logs, guess, p)?;
        }
    }
    let mut assumed_mu = None;
    let identified = match id {
        Some(id) => id,
        None => {
            assumed_mu = match (guess.contact.map(|c| c.contact.floor_mu), test.as_ref().map(|t| t.mu)) {
                (Some(g), Some(bound)) => Some(g.max(bound)),
                (Some(g), None) => Some(g),
                _ => None,
            }
            .filter(|mu| *mu > 0.0);
            let id = identify(guess, logs, IdentifyOptions { floor_mu: assumed_mu, ..opts })?;
            phys = physical_of(&id)?;
            if let Some(p) = &phys {
                test = traction(logs, guess, p)?;
            }
            id
        }
    };
    Ok(Identification { identified, physical: phys.filter(|_| mass_kg.is_some()), traction: test, assumed_mu })
}
