//! The trajectory recorder of a run and the validity monitor of SPEC 1.7 (the peaks
//! of slope, deflection and joint rate against the small-deflection envelope).

use crate::error::Result;
use crate::integrate::{Stats, Status};
use crate::plant::interface::PlantModel;

/// Small-deflection envelope (SPEC 1.7): a run whose peaks exceed it is flagged.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ValidityEnvelope {
    /// Largest admissible |w'| along either link [rad] (0.1).
    pub max_slope: f64,
    /// Largest admissible |w|/L of either link (0.05).
    pub max_deflection_ratio: f64,
}

impl Default for ValidityEnvelope {
    fn default() -> Self {
        ValidityEnvelope { max_slope: 0.1, max_deflection_ratio: 0.05 }
    }
}

/// Peaks of a run against the small-deflection model's validity (SPEC 1.7).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ValidityMonitor {
    /// Peak |w'| over the nodes of each link [rad].
    pub peak_slope: [f64; 2],
    /// Peak |w|/L over the nodes of each link.
    pub peak_deflection_ratio: [f64; 2],
    /// Peak joint rate |θ̇_i| divided by the lowest retained flexible frequency
    /// (joints locked). Near 1 the rotating-beam effect matters (see
    /// `geometric_stiffening`).
    pub peak_rate_ratio: f64,
    /// True when every peak stayed inside the envelope.
    pub within_envelope: bool,
}

/// The sampled trajectory of one run (row-major arrays, one row per output time).
#[derive(Debug, Clone)]
pub struct ArmTrajectory {
    /// Number of coordinates n.
    pub ndof: usize,
    pub t: Vec<f64>,
    /// q, N × n.
    pub q: Vec<f64>,
    /// q̇, N × n.
    pub qd: Vec<f64>,
    /// Tip position of link 2 in the world frame, N × 2.
    pub tip: Vec<f64>,
    /// T + V with the payload in force at that time, N.
    pub energy: Vec<f64>,
    pub validity: ValidityMonitor,
    pub status: Status,
    pub stats: Stats,
}

/// Collects trajectory samples and the validity peaks.
#[derive(Debug, Clone)]
pub struct Recorder {
    pub traj: ArmTrajectory,
    envelope: ValidityEnvelope,
    lowest_flexible: f64,
}

impl Recorder {
    pub fn new<P: PlantModel>(model: &P, envelope: ValidityEnvelope, capacity: usize) -> Result<Self> {
        let n = model.ndof();
        let lowest_flexible = model.frequencies(true)?.first().copied().unwrap_or(f64::INFINITY);
        Ok(Recorder {
            traj: ArmTrajectory {
                ndof: n,
                t: Vec::with_capacity(capacity),
                q: Vec::with_capacity(capacity * n),
                qd: Vec::with_capacity(capacity * n),
                tip: Vec::with_capacity(capacity * 2),
                energy: Vec::with_capacity(capacity),
                validity: ValidityMonitor { within_envelope: true, ..Default::default() },
                status: Status::Ok,
                stats: Stats::default(),
            },
            envelope,
            lowest_flexible,
        })
    }

    /// Records one sample's t, q, q̇ and updates the validity monitor (the tip and the
    /// energy come from the record afterwards: [`crate::sim::derived`]).
    pub fn push<P: PlantModel>(&mut self, model: &P, data: &mut P::Data, t: f64, q: &[f64], qd: &[f64]) {
        let tr = &mut self.traj;
        tr.t.push(t);
        tr.q.extend_from_slice(q);
        tr.qd.extend_from_slice(qd);
        let d = model.deflection(data, q);
        let v = &mut tr.validity;
        for k in 0..2 {
            v.peak_slope[k] = v.peak_slope[k].max(d.max_slope[k]);
            v.peak_deflection_ratio[k] = v.peak_deflection_ratio[k].max(d.max_deflection_ratio[k]);
        }
        v.peak_rate_ratio = v.peak_rate_ratio.max(qd[0].abs().max(qd[1].abs()) / self.lowest_flexible);
        v.within_envelope = v.peak_slope.iter().all(|&s| s <= self.envelope.max_slope)
            && v.peak_deflection_ratio.iter().all(|&r| r <= self.envelope.max_deflection_ratio);
    }

    /// The finished trajectory. A run that did not reach its end is never certified as
    /// inside the envelope: it may have left it between two output samples.
    pub fn finish(mut self, status: Status, stats: Stats) -> ArmTrajectory {
        self.traj.status = status;
        self.traj.stats = stats;
        if status != Status::Ok {
            self.traj.validity.within_envelope = false;
        }
        self.traj
    }
}
