//! The simulator's physics and closed-loop tests, one binary (linking once): each module is one
//! subject.

mod closed_form;
mod feedback;
mod fig5;
mod golden;
mod model_plant;
mod planning;
mod setup;
mod slip_aware;
mod slip_plant;
mod stepper;
