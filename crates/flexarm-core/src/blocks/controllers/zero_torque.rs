//! No control: zero torque.

use std::sync::Arc;

use crate::blocks::controller::{unknown_gain, Command, Controller, OutputKind};
use crate::blocks::signals::{Measurement, Signal};
use crate::error::Result;

/// No control: zero torque.
#[derive(Debug, Clone, Copy, Default)]
pub struct ZeroTorque;

impl Controller for ZeroTorque {
    fn name(&self) -> &str {
        "none"
    }
    fn inputs(&self) -> Vec<Signal> {
        vec![]
    }
    fn output_kind(&self) -> OutputKind {
        OutputKind::Torque
    }
    fn output(&self, _m: &Measurement, _x: &[f64]) -> Result<Command> {
        Ok(Command::torque([0.0; 2]))
    }
    fn with_gains(&self, values: &[(&str, f64)]) -> Result<Arc<dyn Controller>> {
        match values.first() {
            Some((n, _)) => Err(unknown_gain(self, n)),
            None => Ok(Arc::new(*self)),
        }
    }
}
