//! M(q) and h(q, q̇) of the reduced model (module doc of [`super`]): the moment form
//! without geometric stiffening, the point sums over the Gauss rule with it, and the
//! kernels they share (point Jacobians, mass accumulation, the elastic force).

use super::{ArmData, ArmModel, Link2Frame, PayloadRows, PointKin};
use crate::num::linalg::{dot, mirror_upper, small_n};
use crate::plant::interface::PlantModel;

impl ArmModel {
    /// Point kinematics on link k at quadrature point p (or the end when `p` is None).
    /// Fills `gq` with G η when geometric stiffening is on.
    pub(super) fn point_kin(&self, k: usize, p: Option<usize>, q: &[f64], qd: &[f64], gq: &mut [f64]) -> PointKin {
        let (r, o) = (self.layout.r[k], self.layout.off[k]);
        let (eta, etad) = (&q[o..o + r], &qd[o..o + r]);
        let (x, shape, g) = match p {
            Some(p) => {
                let pts = &self.points[k];
                let g = if pts.fshort.is_empty() { &[][..] } else { &pts.fshort[p * r * r..(p + 1) * r * r] };
                (pts.x[p], &pts.shape[p * r..(p + 1) * r], g)
            }
            None => (self.layout.params.link_lengths[k], &self.ends[k].u[..], &self.ends[k].g[..]),
        };
        let w = dot(shape, eta);
        let wd = dot(shape, etad);
        if g.is_empty() {
            return PointKin { w, wd, s: x, sd: 0.0, sdd0: 0.0 };
        }
        let gq = &mut gq[..r];
        let mut sdd0 = 0.0;
        for i in 0..r {
            let row = &g[i * r..(i + 1) * r];
            gq[i] = dot(row, eta);
            sdd0 -= etad[i] * dot(row, etad);
        }
        PointKin { w, wd, s: x - 0.5 * dot(eta, gq), sd: -dot(gq, etad), sdd0 }
    }

    /// Writes the body-frame Jacobian rows (jx, jy) of a point on link 1 and returns its
    /// body-frame velocity and velocity-product acceleration (v, a).
    #[allow(clippy::too_many_arguments)] // the kinematic quantities of one point, as in the formulas
    pub(super) fn link1_rows(&self, pk: &PointKin, shape: &[f64], gs: bool, qd: &[f64], gq: &[f64], jx: &mut [f64], jy: &mut [f64]) -> ([f64; 2], [f64; 2]) {
        let o = self.layout.off[0];
        let th1d = qd[0];
        jx.fill(0.0);
        jy.fill(0.0);
        jx[0] = -pk.w;
        jy[0] = pk.s;
        for i in 0..self.layout.r[0] {
            jy[o + i] = shape[i];
            if gs {
                jx[o + i] = -gq[i];
            }
        }
        let v = [pk.sd - th1d * pk.w, pk.wd + th1d * pk.s];
        let a = [pk.sdd0 - th1d * pk.wd - th1d * v[1], th1d * pk.sd + th1d * v[0]];
        (v, a)
    }

    /// Fills `d.mass` = M(q) and `d.bias` = h(q, q̇) (SPEC 1.4). Allocation-free.
    /// Moment form without geometric stiffening, point by point with it (module doc).
    pub fn compute_dynamics(&self, d: &mut ArmData, q: &[f64], qd: &[f64]) {
        self.dynamics_upper(d, q, qd);
        small_n!(self.ndof(), mirror_upper, d.mass.as_mut_slice());
    }

    /// [`Self::compute_dynamics`] without mirroring: M(q) on the upper triangle of
    /// `d.mass` only (what the bordered solve reads; the lower triangle is stale).
    pub(super) fn dynamics_upper(&self, d: &mut ArmData, q: &[f64], qd: &[f64]) {
        let base = if self.layout.params.geometric_stiffening { &self.rotary_mass } else { &self.moment_base };
        d.mass.as_mut_slice().copy_from_slice(base.as_slice());
        d.bias.as_mut_slice().fill(0.0);
        if self.layout.params.geometric_stiffening {
            self.dynamics_points(d, q, qd);
        } else {
            self.dynamics_moments(d, q, qd);
        }
    }

    /// Moment form of the beam, motor and payload terms (no geometric stiffening):
    /// adds their state-dependent parts to the upper triangle of `d.mass` (which
    /// starts from `moment_base`, holding the constant ones) and to `d.bias`.
    ///
    /// Link 1 (points at x, w = n·η1, with the joint-2 motor): J_x = −w e_θ1,
    /// J_y = x e_θ1 + n, a = (−2θ̇1 ẇ − θ̇1² x, −θ̇1² w), so M_θ1θ1 += x2 + η1ᵀSη1,
    /// M_θ1η1 += sx, M_η1η1 += S, h_θ1 += 2θ̇1 η1ᵀSη̇1, h_η1 −= θ̇1² Sη1.
    ///
    /// Link 2 (frame at α, points at x, w = n·η2): J_x = E_x − w c, J_y = E_y + x c + N
    /// with (E_x, E_y) = R(−β)J_e, c = ∂α̇/∂q̇ and N = n placed at η2;
    /// a = (A0 − 2α̇ẇ − α̇² x, A1 − α̇² w) with (A0, A1) the joint-2 terms. Summed:
    /// M += m(E_xE_xᵀ + E_yE_yᵀ) + (W2 + x2) ccᵀ + sym(c, x1 E_y − W1 E_x + sx)
    ///    + sym(E_y, s) + S, with W1 = s·η2, W2 = η2ᵀSη2 and sym(a, b) = abᵀ + baᵀ.
    pub(super) fn dynamics_moments(&self, d: &mut ArmData, q: &[f64], qd: &[f64]) {
        // Small reductions: the same kernel with the sizes known to the compiler (the
        // loops are a few iterations long; unrolled they cost a fraction).
        match (self.layout.r[0], self.layout.r[1]) {
            (2, 1) => self.moments_kernel(d, q, qd, 2, 1),
            (1, 1) => self.moments_kernel(d, q, qd, 1, 1),
            (2, 2) => self.moments_kernel(d, q, qd, 2, 2),
            (3, 3) => self.moments_kernel(d, q, qd, 3, 3),
            (5, 3) => self.moments_kernel(d, q, qd, 5, 3),
            (r1, r2) => self.moments_kernel(d, q, qd, r1, r2),
        }
    }

    /// [`Self::dynamics_moments`] for link sizes r1 = `self.layout.r[0]`, r2 = `self.layout.r[1]`.
    #[inline(always)]
    pub(super) fn moments_kernel(&self, d: &mut ArmData, q: &[f64], qd: &[f64], r1: usize, r2: usize) {
        let n = 2 + r1 + r2;
        let (o1, o2) = (2, 2 + r1);
        let ArmData { mass, bias, jx: c, jy: g, jex: ex, jey: ey, aux: sp, gq: sq, payload_mass, payload_rows, .. } = d;
        // Every buffer cut to its length here, so the indexing below is provably in
        // bounds for the literal sizes (no checks left in the unrolled loops).
        let (m_sl, h_sl) = (&mut mass.as_mut_slice()[..n * n], &mut bias.as_mut_slice()[..n]);
        let (c, g, ex, ey, sp) = (&mut c[..n], &mut g[..n], &mut ex[..n], &mut ey[..n], &mut sp[..n]);
        let sq = &mut sq[..r1.max(r2)];
        let (q, qd) = (&q[..n], &qd[..n]);
        let th1d = qd[0];

        // Link 1 with the joint-2 motor.
        let (eta1, eta1d) = (&q[o1..o1 + r1], &qd[o1..o1 + r1]);
        let mo = &self.moments[0];
        let mo_ss = &mo.ss[..r1 * r1];
        for (s, row) in sq[..r1].iter_mut().zip(mo_ss.chunks_exact(r1)) {
            *s = dot(row, eta1);
        }
        m_sl[0] += dot(eta1, &sq[..r1]);
        h_sl[0] += 2.0 * th1d * dot(&sq[..r1], eta1d);
        for j in 0..r1 {
            h_sl[o1 + j] -= th1d * th1d * sq[j];
        }

        // Joint 2 at x = L1: velocity V_e = (−θ̇1 u_e, u̇_e + θ̇1 L1), velocity-product
        // acceleration (−θ̇1 u̇_e, 0), both in link 1's frame; rotated by −β below.
        let l1 = self.layout.params.link_lengths[0];
        let (urow, vrow) = (&self.ends[0].u[..r1], &self.ends[0].v[..r1]);
        let (u_e, u_ed) = (dot(urow, eta1), dot(urow, eta1d));
        let (v_e, v_ed) = (dot(vrow, eta1), dot(vrow, eta1d));
        let beta = q[1] + v_e;
        let betad = qd[1] + v_ed;
        let alphad = th1d + betad;
        let (sb, cb) = beta.sin_cos();
        let rot = |x: f64, y: f64| [cb * x + sb * y, -sb * x + cb * y];
        let rv = rot(-th1d * u_e, u_ed + th1d * l1);
        let ra = rot(-th1d * u_ed, 0.0);
        ex.fill(0.0);
        ey.fill(0.0);
        c.fill(0.0);
        [ex[0], ey[0]] = rot(-u_e, l1);
        c[0] = 1.0;
        c[1] = 1.0;
        for i in 0..r1 {
            ex[o1 + i] = sb * urow[i];
            ey[o1 + i] = cb * urow[i];
            c[o1 + i] = vrow[i];
        }

        // Link 2 with the current payload (a point at x = L2 with shape row u_tip).
        let (eta2, eta2d) = (&q[o2..o2 + r2], &qd[o2..o2 + r2]);
        let mo = &self.moments[1];
        let (mp, l2) = (*payload_mass, self.layout.params.link_lengths[1]);
        let trow = &self.ends[1].u[..r2];
        let (mo_s, mo_sx, mo_ss) = (&mo.s[..r2], &mo.sx[..r2], &mo.ss[..r2 * r2]);
        let (ut, utd) = (dot(trow, eta2), dot(trow, eta2d));
        let mt = mo.m + mp;
        let x1 = mo.x1 + mp * l2;
        let x2 = mo.x2 + mp * l2 * l2;
        for i in 0..r2 {
            sq[i] = dot(&mo_ss[i * r2..(i + 1) * r2], eta2) + mp * trow[i] * ut;
        }
        let w1 = dot(mo_s, eta2) + mp * ut;
        let w1d = dot(mo_s, eta2d) + mp * utd;
        let xw = dot(mo_sx, eta2) + mp * l2 * ut;
        let w2 = dot(eta2, &sq[..r2]);
        let wd = dot(eta2d, &sq[..r2]);
        sp.fill(0.0);
        for k in 0..n {
            g[k] = x1 * ey[k] - w1 * ex[k];
        }
        for i in 0..r2 {
            sp[o2 + i] = mo_s[i] + mp * trow[i];
            g[o2 + i] += mo_sx[i] + mp * l2 * trow[i];
        }
        // E_x, E_y and c vanish on η2, s on (θ1, θ2, η1): columns before η2 take every
        // term; η2 columns take c gᵀ + E_y sᵀ above the η2 block and S in it.
        let cc = w2 + x2;
        if n <= 12 {
            for j in 0..o2 {
                let (exj, eyj, cj, gj) = (ex[j], ey[j], c[j], g[j]);
                let col = &mut m_sl[j * n..=j * n + j];
                for (i, mij) in col.iter_mut().enumerate() {
                    *mij += mt * (ex[i] * exj + ey[i] * eyj) + cc * c[i] * cj + c[i] * gj + g[i] * cj;
                }
            }
            for j in 0..r2 {
                let (gj, spj) = (g[o2 + j], sp[o2 + j]);
                let col = &mut m_sl[(o2 + j) * n..=o2 + j + (o2 + j) * n];
                let (above, block) = col.split_at_mut(o2);
                for (i, mij) in above.iter_mut().enumerate() {
                    *mij += c[i] * gj + ey[i] * spj;
                }
                for (i, mij) in block.iter_mut().enumerate() {
                    *mij += mp * trow[i] * trow[j];
                }
            }
        } else {
            // The same sums over the supports only (E_x, E_y, c and g vanish before η2
            // outside `joint2_support`, the tip row outside `tip_support`): the
            // nodal models' rows are unit vectors, so O(n) entries instead of O(n²).
            let (js, ts) = (&self.joint2_support, &self.tip_support);
            for (b, &j) in js.iter().enumerate() {
                let (exj, eyj, cj, gj) = (ex[j], ey[j], c[j], g[j]);
                for &i in &js[..=b] {
                    m_sl[i + j * n] += mt * (ex[i] * exj + ey[i] * eyj) + cc * c[i] * cj + c[i] * gj + g[i] * cj;
                }
            }
            for j in 0..r2 {
                let (gj, spj) = (g[o2 + j], sp[o2 + j]);
                for &i in js {
                    m_sl[i + (o2 + j) * n] += c[i] * gj + ey[i] * spj;
                }
            }
            for (b, &j) in ts.iter().enumerate() {
                for &i in &ts[..=b] {
                    m_sl[o2 + i + (o2 + j) * n] += mp * trow[i] * trow[j];
                }
            }
        }
        let a0 = ra[0] - th1d * rv[1];
        let a1 = ra[1] + th1d * rv[0];
        let ad2 = alphad * alphad;
        let sa0 = mt * a0 - 2.0 * alphad * w1d - ad2 * x1;
        let sa1 = mt * a1 - ad2 * w1;
        let sc = a1 * x1 - ad2 * xw - (a0 * w1 - 2.0 * alphad * wd - ad2 * xw);
        for k in 0..n {
            h_sl[k] += ex[k] * sa0 + ey[k] * sa1 + c[k] * sc;
        }
        for i in 0..r2 {
            h_sl[o2 + i] += a1 * sp[o2 + i] - ad2 * sq[i];
        }
        // The payload point (x = L2, w = u_tip): J_x = E_x − w c, J_y = E_y + L2 c + N,
        // a = (A0 − 2α̇ẇ − α̇² L2, A1 − α̇² w).
        let PayloadRows { jx: pjx, jy: pjy, a: pa } = payload_rows;
        for k in 0..n {
            pjx[k] = ex[k] - ut * c[k];
            pjy[k] = ey[k] + l2 * c[k];
        }
        for i in 0..r2 {
            pjy[o2 + i] += trow[i];
        }
        *pa = [a0 - 2.0 * alphad * utd - ad2 * l2, a1 - ad2 * ut];
    }

    /// Point-by-point form (geometric stiffening): adds the beam, motor and payload
    /// terms to the upper triangle of `d.mass` and to `d.bias`.
    pub(super) fn dynamics_points(&self, d: &mut ArmData, q: &[f64], qd: &[f64]) {
        let n = self.ndof();
        let gs = self.layout.params.geometric_stiffening;
        let ArmData { mass, bias, jx, jy, jex, jey, gq, payload_mass, payload_rows, .. } = d;
        let m_sl = mass.as_mut_slice();
        let h_sl = bias.as_mut_slice();
        let th1d = qd[0];

        // Link 1 beam points: support {θ1} ∪ η1.
        let (r1, o1) = (self.layout.r[0], self.layout.off[0]);
        let pts = &self.points[0];
        for p in 0..pts.x.len() {
            let pk = self.point_kin(0, Some(p), q, qd, gq);
            let (_, a) = self.link1_rows(&pk, &pts.shape[p * r1..(p + 1) * r1], gs, qd, gq, jx, jy);
            accumulate(m_sl, h_sl, n, pts.mass[p], jx, jy, a, Some((o1, r1)));
        }

        // End of link 1 (joint 2): its Jacobian J_e and velocity V_e feed link 2.
        let (ve, ae) = self.joint2_rows(q, qd, gq, jex, jey);
        if self.layout.params.joint2_mass > 0.0 {
            let a = [ae[0] - th1d * ve[1], ae[1] + th1d * ve[0]];
            accumulate(m_sl, h_sl, n, self.layout.params.joint2_mass, jex, jey, a, Some((o1, r1)));
        }

        // Link 2 beam points and the payload, in the frame at α.
        let frame = self.link2_frame(q, qd, ve, ae, jex, jey);
        let r2 = self.layout.r[1];
        let pts = &self.points[1];
        let np = pts.x.len();
        for p in 0..=np {
            let (pk, shape, m) = if p < np {
                (self.point_kin(1, Some(p), q, qd, gq), &pts.shape[p * r2..(p + 1) * r2], pts.mass[p])
            } else {
                (self.point_kin(1, None, q, qd, gq), &self.ends[1].u[..], *payload_mass)
            };
            let a = self.link2_point_rows(&frame, &pk, shape, gq, jex, jey, jx, jy);
            if p == np {
                payload_rows.jx.copy_from_slice(jx);
                payload_rows.jy.copy_from_slice(jy);
                payload_rows.a = a;
            }
            if m != 0.0 {
                accumulate(m_sl, h_sl, n, m, jx, jy, a, None);
            }
        }
    }

    /// Jacobian rows (jex, jey) of joint 2 (the end of link 1) in link 1's frame, and
    /// its body-frame velocity V_e and velocity-product acceleration.
    pub(super) fn joint2_rows(&self, q: &[f64], qd: &[f64], gq: &mut [f64], jex: &mut [f64], jey: &mut [f64]) -> ([f64; 2], [f64; 2]) {
        let th1d = qd[0];
        let pe = self.point_kin(0, None, q, qd, gq);
        let (ve, _) = self.link1_rows(&pe, &self.ends[0].u, self.layout.params.geometric_stiffening, qd, gq, jex, jey);
        (ve, [pe.sdd0 - th1d * pe.wd, th1d * pe.sd])
    }

    /// The frame of link 2 at α = θ1 + β, β = θ2 + v_e: rotates joint 2's rows
    /// (from [`Self::joint2_rows`]) into it in place and returns its rates.
    pub(super) fn link2_frame(&self, q: &[f64], qd: &[f64], ve: [f64; 2], ae: [f64; 2], jex: &mut [f64], jey: &mut [f64]) -> Link2Frame {
        let (r1, o1) = (self.layout.r[0], self.layout.off[0]);
        let vrow = &self.ends[0].v;
        let beta = q[1] + dot(vrow, &q[o1..o1 + r1]);
        let betad = qd[1] + dot(vrow, &qd[o1..o1 + r1]);
        let (sb, cb) = beta.sin_cos();
        let rot = |x: f64, y: f64| [cb * x + sb * y, -sb * x + cb * y];
        for i in 0..self.ndof() {
            [jex[i], jey[i]] = rot(jex[i], jey[i]);
        }
        Link2Frame { alphad: qd[0] + betad, betad, rv: rot(ve[0], ve[1]), ra: rot(ae[0], ae[1]) }
    }

    /// Jacobian rows (jx, jy) in the link-2 frame of a point on link 2 with kinematics
    /// `pk` and shape row `shape`; returns its velocity-product acceleration.
    #[allow(clippy::too_many_arguments)]
    pub(super) fn link2_point_rows(&self, f: &Link2Frame, pk: &PointKin, shape: &[f64], gq: &[f64], jex: &[f64], jey: &[f64], jx: &mut [f64], jy: &mut [f64]) -> [f64; 2] {
        let (r1, o1) = (self.layout.r[0], self.layout.off[0]);
        let (r2, o2) = (self.layout.r[1], self.layout.off[1]);
        let vrow = &self.ends[0].v;
        jx.copy_from_slice(jex);
        jy.copy_from_slice(jey);
        // ∂α̇/∂q̇ = e_θ1 + e_θ2 + v-row of link 1.
        for col in [0, 1] {
            jx[col] -= pk.w;
            jy[col] += pk.s;
        }
        for i in 0..r1 {
            jx[o1 + i] -= pk.w * vrow[i];
            jy[o1 + i] += pk.s * vrow[i];
        }
        for i in 0..r2 {
            jy[o2 + i] += shape[i];
            if self.layout.params.geometric_stiffening {
                jx[o2 + i] -= gq[i];
            }
        }
        let (rv, ra, alphad, betad) = (f.rv, f.ra, f.alphad, f.betad);
        let v = [rv[0] + pk.sd - alphad * pk.w, rv[1] + pk.wd + alphad * pk.s];
        let vd0 = [betad * rv[1] + ra[0] + pk.sdd0 - alphad * pk.wd, -betad * rv[0] + ra[1] + alphad * pk.sd];
        [vd0[0] - alphad * v[1], vd0[1] + alphad * v[0]]
    }
}

/// M += m (jxᵀjx + jyᵀjy) on the upper triangle, h += m (jx a_x + jy a_y). With
/// `support = Some((o, r))` only columns {0} ∪ [o, o + r) are non-zero.
#[allow(clippy::too_many_arguments)]
#[inline]
pub(super) fn accumulate(mass: &mut [f64], bias: &mut [f64], n: usize, m: f64, jx: &[f64], jy: &[f64], a: [f64; 2], support: Option<(usize, usize)>) {
    let mut upd = |i: usize, j: usize| {
        mass[i + j * n] += m * (jx[i] * jx[j] + jy[i] * jy[j]);
    };
    match support {
        Some((o, r)) => {
            upd(0, 0);
            for j in o..o + r {
                upd(0, j);
                for i in o..=j {
                    upd(i, j);
                }
            }
            bias[0] += m * (jx[0] * a[0] + jy[0] * a[1]);
            for i in o..o + r {
                bias[i] += m * (jx[i] * a[0] + jy[i] * a[1]);
            }
        }
        None => {
            for j in 0..n {
                for i in 0..=j {
                    upd(i, j);
                }
                bias[j] += m * (jx[j] * a[0] + jy[j] * a[1]);
            }
        }
    }
}

/// M += m (jxᵀjx + jyᵀjy) (both triangles), h += m (jx a_x + jy a_y).
#[inline(always)]
pub(super) fn add_point_mass(mass: &mut [f64], bias: &mut [f64], jx: &[f64], jy: &[f64], a: [f64; 2], m: f64, n: usize) {
    let (mass, bias, jx, jy) = (&mut mass[..n * n], &mut bias[..n], &jx[..n], &jy[..n]);
    for j in 0..n {
        let (xj, yj) = (m * jx[j], m * jy[j]);
        for i in 0..n {
            mass[i + j * n] += jx[i] * xj + jy[i] * yj;
        }
        bias[j] += xj * a[0] + yj * a[1];
    }
}

/// rhs = −h − K q − C q̇ (`damping` = C, or None when there is none). K and C vanish in
/// the two joint columns (column-major: one column per q_j); `rows[j]`: the rows
/// where column j of K or C can be nonzero (used for n > 12).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub(super) fn elastic_force(rhs: &mut [f64], bias: &[f64], k: &[f64], damping: Option<&[f64]>, rows: &[std::ops::Range<usize>], q: &[f64], qd: &[f64], n: usize) {
    let (rhs, bias, k, q, qd) = (&mut rhs[..n], &bias[..n], &k[..n * n], &q[..n], &qd[..n]);
    for i in 0..n {
        rhs[i] = -bias[i];
    }
    // The literal small sizes sweep whole columns (unrolled); larger ones only the rows
    // where K and C can be nonzero.
    let rows = |j: usize| if n <= 12 { 0..n } else { rows[j].clone() };
    for j in 2..n {
        let qj = q[j];
        for i in rows(j) {
            rhs[i] -= k[i + j * n] * qj;
        }
    }
    if let Some(c) = damping {
        let c = &c[..n * n];
        for j in 2..n {
            let qdj = qd[j];
            for i in rows(j) {
                rhs[i] -= c[i + j * n] * qdj;
            }
        }
    }
}
