//! The link frames of the arm (SPEC 1.3): link 1 at the origin turned by θ1, link 2 at
//! joint 2 turned by α = θ1 + θ2 + v_e; and the rigid arm's joint positions.

/// Body frames of the two links (SPEC 1.3).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LinkFrames {
    /// Origin of each link frame in the world [m]: (0, 0) and joint 2.
    pub origin: [[f64; 2]; 2],
    /// Angle of each link frame [rad]: θ1 and α = θ1 + θ2 + v_e.
    pub angle: [f64; 2],
}

impl LinkFrames {
    /// Frames for joint angles `theta` and the body-frame end of link 1
    /// `end1 = (s_1(L1), w_1(L1), w_1'(L1))`.
    pub fn new(theta: [f64; 2], end1: [f64; 3]) -> Self {
        let mut f = LinkFrames { origin: [[0.0; 2]; 2], angle: [theta[0], theta[0] + theta[1] + end1[2]] };
        f.origin[1] = f.to_world(0, end1[0], end1[1]);
        f
    }

    /// World position of the body-frame point (s, w) of `link` (0 or 1).
    #[inline]
    pub fn to_world(&self, link: usize, s: f64, w: f64) -> [f64; 2] {
        let (sn, cs) = self.angle[link].sin_cos();
        let o = self.origin[link];
        [o[0] + cs * s - sn * w, o[1] + sn * s + cs * w]
    }
}

/// World positions of the base, joint 2 and the tip of the rigid two-link arm with
/// link lengths `lengths` at joint angles `theta`.
pub fn rigid_joint_positions(lengths: [f64; 2], theta: [f64; 2]) -> [[f64; 2]; 3] {
    let f = LinkFrames::new(theta, [lengths[0], 0.0, 0.0]);
    [[0.0, 0.0], f.origin[1], f.to_world(1, lengths[1], 0.0)]
}
