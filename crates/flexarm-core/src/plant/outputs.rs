//! Plant outputs of a record: the tip position (SPEC 1.3) and the energy T + V
//! (SPEC 1.4) of every sample from its q, q̇ and the payload in force. The open and the
//! closed loop compute them after the run from the record ([`crate::sim::derived`]).

use crate::plant::interface::{PlantModel, Workspace};

/// Tip positions (M × 2, row-major) of the rows of `q` (M × n).
pub fn tips<P: PlantModel>(plant: &P, q: &[f64]) -> Vec<f64> {
    let mut d = plant.data();
    q.chunks_exact(plant.ndof()).flat_map(|qi| plant.joint_and_tip(&mut d, qi).1).collect()
}

/// T + V (M) of the rows of `q`, `qd` (M × n) with the payload mass of each from
/// `payload` (one per row).
pub fn energies<P: PlantModel>(plant: &P, q: &[f64], qd: &[f64], payload: impl IntoIterator<Item = f64>) -> Vec<f64> {
    let n = plant.ndof();
    let mut d = plant.data();
    q.chunks_exact(n)
        .zip(qd.chunks_exact(n))
        .zip(payload)
        .map(|((qi, qdi), m)| {
            *d.payload_mass_mut() = m;
            plant.energy(&mut d, qi, qdi)
        })
        .collect()
}
