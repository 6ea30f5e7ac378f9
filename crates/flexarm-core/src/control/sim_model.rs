//! Adaptive internal model in the Serrani–Isidori–Marconi form ("SIM", IEEE TAC 46(8),
//! 2001), beside the paper's law ([`super::internal_model`], SPEC 3.3, unchanged).
//!
//! The difference to the paper's law is what drives ζ: here it is the very signal that
//! acts on the plant, so ζ is a filter of the applied control,
//!
//! ```text
//! s    = sat(l, ϑ̂),   ϑ̂ = ė̂ + k ê
//! u    = Ψ̂ ζ − K_s s                         (ν0 = u + (1 + ka) θ̈_r, ν = ν0 − ka θ̈)
//! ζ̇    = F ζ + G u  =  (F + GΨ̂) ζ − K_s G s
//! Ψ̂̇    = −γ s Wζ / (μ + ζᵀWζ)   (normalised)   or   −γ s Wζ / μ   (plain), for t ≥ t_adapt
//! ```
//!
//! In the paper's parametrisation this is Kc2 = K_s, Kc1 = k K_s and its ζ gain K = K_s.
//! With exact feedback linearisation and a frozen Ψ̂ the transfer from an input
//! perturbation (Ψ̂ − Ψ)ζ to s is T = H P_F / (P_A + K_s H P_F) (H: plant and observer
//! from u to ϑ̂, P_A the characteristic polynomial of F + GΨ̂); at a root jσ of P_A it is
//! exactly 1/K_s — real and positive, whatever the plant — which is why the gradient
//! converges here and not in the paper's form.
//!
//! * Dimension d = 2 m for m frequencies σ0·h_1 … σ0·h_m (`harmonics`; `[1]` is one
//!   frequency, `[1, 10]` the paper's (σ, 10σ)), at most [`MAX_FREQS`].
//! * F: companion matrix (ones on the superdiagonal, last row = `f_row`) of
//!   ∏(λ − p_j) over d Hurwitz poles, given as groups: (re, 0) one real pole,
//!   (re, im > 0) the pair re ± j im. G = e_d.
//! * Φ(σ0): companion of ∏_k (λ² + (σ0 h_k)²); Ψ0 = row Φ(σ0) − row F, so
//!   F + GΨ0 = Φ(σ0). Ψ̂(0) = Ψ0.
//! * The integrated state is ΔΨ̂ = Ψ̂ − Ψ0 (0 at the start), so its error allowance is
//!   the absolute tolerance and not rtol·|Ψ0| (|Ψ0| reaches 1e6 at σ0 = 10, d = 4).
//!
//! Per joint, state layout (2 d): `[ζ_1 … ζ_d, ΔΨ̂_1 … ΔΨ̂_d]`.

use super::linear_check::{sigma_path, JointLoop, StabilityCheck};
use super::observer::{HighGainObserver, OBSERVER_STATES};
use crate::error::{check_finite, check_nonneg, check_positive};
use crate::{FlexError, Result};
use nalgebra::{Complex, DMatrix};

pub use super::companion::companion_frequencies_into;

/// Largest number of internal-model frequencies.
pub const MAX_FREQS: usize = 4;
/// Largest internal-model dimension (2 per frequency).
pub const MAX_IM_DIM: usize = 2 * MAX_FREQS;
const _: () = assert!(MAX_IM_DIM <= super::companion::MAX_DEGREE);

/// Parameters of the SIM internal model and its stabiliser (the same for both joints).
/// Fixed-size storage (the first `n_freqs` harmonics, `n_groups` pole groups and
/// d = 2·`n_freqs` weights are used) keeps it `Copy` and allocation-free.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SimParams {
    /// Frequencies of Ψ0 as multiples of σ0 (each finite, > 0, distinct).
    pub harmonics: [f64; MAX_FREQS],
    pub n_freqs: usize,
    /// Pole groups of F: (re, 0) a real pole, (re, im > 0) the pair re ± j im; re < 0.
    /// Their total count of poles must be d = 2·`n_freqs`.
    pub f_poles: [[f64; 2]; MAX_IM_DIM],
    pub n_groups: usize,
    /// k > 0 in ϑ̂ = ė̂ + k ê.
    pub k: f64,
    /// Stabiliser gain K_s > 0 (also the gain that drives ζ).
    pub k_s: f64,
    /// ka ≥ 0, coefficient of the measured-acceleration feedback (paper: 1).
    pub ka: f64,
    /// Saturation level l > 0 of s = sat(l, ϑ̂).
    pub sat_level: f64,
    /// Adaptation gain γ ≥ 0.
    pub gamma: f64,
    /// Normalised gradient Ψ̂̇ = −γ s Wζ/(μ + ζᵀWζ) (true) or plain −γ s Wζ/μ (false).
    pub normalised: bool,
    /// μ > 0.
    pub mu: f64,
    /// Diagonal weights W (d of them, each > 0).
    pub weights: [f64; MAX_IM_DIM],
    /// Adaptation on for t ≥ t_adapt (≥ 0, may be +∞).
    pub t_adapt: f64,
    /// σ0 > 0: Ψ0 is built for the frequencies σ0·h_k.
    pub sigma0: f64,
    /// Absolute-tolerance scale of the ζ states (> 0; atol_i = atol · scale).
    pub tol_scale_zeta: f64,
    /// Absolute-tolerance scale of the ΔΨ̂ states (> 0).
    pub tol_scale_psi: f64,
}

impl Default for SimParams {
    /// The case-1 design (one frequency, σ0 = 1): F poles −3, −4, k = 1, K_s = 20,
    /// ka = 1, l = 1, normalised gradient γ = 60, μ = 1e-6, W = I, t_adapt = 4 s.
    fn default() -> Self {
        Self::new(&[1.0], &[[-3.0, 0.0], [-4.0, 0.0]]).expect("default design is valid")
    }
}

impl SimParams {
    /// The defaults (see [`Default`]) with the given harmonics and F pole groups.
    pub fn new(harmonics: &[f64], f_poles: &[[f64; 2]]) -> Result<Self> {
        if harmonics.is_empty() || harmonics.len() > MAX_FREQS {
            return Err(FlexError::shape("harmonics", harmonics.len(), format!("1 to {MAX_FREQS} entries")));
        }
        if f_poles.len() > MAX_IM_DIM {
            return Err(FlexError::shape("f_poles", f_poles.len(), format!("at most {MAX_IM_DIM} groups")));
        }
        let mut h = [0.0; MAX_FREQS];
        h[..harmonics.len()].copy_from_slice(harmonics);
        let mut p = [[0.0; 2]; MAX_IM_DIM];
        p[..f_poles.len()].copy_from_slice(f_poles);
        let s = Self {
            harmonics: h,
            n_freqs: harmonics.len(),
            f_poles: p,
            n_groups: f_poles.len(),
            k: 1.0,
            k_s: 20.0,
            ka: 1.0,
            sat_level: 1.0,
            gamma: 60.0,
            normalised: true,
            mu: 1e-6,
            weights: [1.0; MAX_IM_DIM],
            t_adapt: 4.0,
            sigma0: 1.0,
            tol_scale_zeta: 1.0,
            tol_scale_psi: 1.0,
        };
        s.validate()?;
        Ok(s)
    }

    /// Internal-model dimension d = 2·`n_freqs`.
    pub fn dim(&self) -> usize {
        2 * self.n_freqs
    }

    /// The used harmonics.
    pub fn harmonics(&self) -> &[f64] {
        &self.harmonics[..self.n_freqs]
    }

    /// The used pole groups.
    pub fn pole_groups(&self) -> &[[f64; 2]] {
        &self.f_poles[..self.n_groups]
    }

    /// All d poles of F (each pair as re + j im, re − j im).
    pub fn poles(&self) -> Vec<Complex<f64>> {
        let mut v = Vec::with_capacity(self.dim());
        for &[re, im] in self.pole_groups() {
            v.push(Complex::new(re, im));
            if im != 0.0 {
                v.push(Complex::new(re, -im));
            }
        }
        v
    }

    /// Checks every field; errors name it.
    pub fn validate(&self) -> Result<()> {
        if self.n_freqs == 0 || self.n_freqs > MAX_FREQS {
            return Err(FlexError::shape("harmonics", self.n_freqs, format!("1 to {MAX_FREQS} entries")));
        }
        for (i, &h) in self.harmonics().iter().enumerate() {
            check_positive(&format!("harmonics[{i}]"), h)?;
            if self.harmonics()[..i].contains(&h) {
                return Err(FlexError::param(format!("harmonics[{i}]"), h, "must differ from the other harmonics"));
            }
        }
        let mut count = 0;
        for (i, &[re, im]) in self.pole_groups().iter().enumerate() {
            if !(re.is_finite() && re < 0.0) {
                return Err(FlexError::param(format!("f_poles[{i}]"), re, "real part must be finite and < 0 (F Hurwitz)"));
            }
            if !(im.is_finite() && im >= 0.0) {
                return Err(FlexError::param(
                    format!("f_poles[{i}]"),
                    im,
                    "imaginary part must be finite and >= 0 (0: real pole, > 0: the pair re ± j im)",
                ));
            }
            count += if im == 0.0 { 1 } else { 2 };
        }
        if count != self.dim() {
            return Err(FlexError::shape(
                "f_poles",
                format!("{count} poles"),
                format!("{} poles (2 per harmonic; a complex group counts 2)", self.dim()),
            ));
        }
        check_positive("k", self.k)?;
        check_positive("k_s", self.k_s)?;
        check_nonneg("ka", self.ka)?;
        check_positive("sat_level", self.sat_level)?;
        check_nonneg("gamma", self.gamma)?;
        check_positive("mu", self.mu)?;
        for (i, &w) in self.weights[..self.dim()].iter().enumerate() {
            check_positive(&format!("weights[{i}]"), w)?;
        }
        if self.t_adapt.is_nan() || self.t_adapt < 0.0 {
            return Err(FlexError::param("t_adapt", self.t_adapt, "must be >= 0 (may be +inf = never)"));
        }
        check_positive("sigma0", self.sigma0)?;
        check_positive("tol_scale_zeta", self.tol_scale_zeta)?;
        check_positive("tol_scale_psi", self.tol_scale_psi)
    }
}

/// Coefficients c[0..=n] (c[k] multiplies λ^k, c[n] = 1) of ∏(λ − r) over complex
/// roots; the imaginary parts cancel for conjugate-closed root sets.
fn monic_from_roots(roots: &[Complex<f64>]) -> Vec<Complex<f64>> {
    let mut c = vec![Complex::new(1.0, 0.0)];
    for &r in roots {
        let mut next = vec![Complex::new(0.0, 0.0); c.len() + 1];
        for (k, &ck) in c.iter().enumerate() {
            next[k + 1] += ck;
            next[k] -= r * ck;
        }
        c = next;
    }
    c
}

/// Companion last row `a` (char. polynomial λ^d − Σ a_k λ^k) whose roots are `roots`
/// (a conjugate-closed set).
pub fn companion_row(roots: &[Complex<f64>]) -> Vec<f64> {
    let c = monic_from_roots(roots);
    c[..roots.len()].iter().map(|z| -z.re).collect()
}

/// Last row of Φ(σ) for the frequencies σ·h_k: roots ±j σ h_k.
pub fn phi_row(sigma: f64, harmonics: &[f64]) -> Vec<f64> {
    let roots: Vec<Complex<f64>> =
        harmonics.iter().flat_map(|&h| [Complex::new(0.0, sigma * h), Complex::new(0.0, -sigma * h)]).collect();
    companion_row(&roots)
}

/// d × d companion matrix with last row `row`.
pub fn companion_matrix(row: &[f64]) -> DMatrix<f64> {
    let d = row.len();
    let mut m = DMatrix::zeros(d, d);
    for i in 0..d.saturating_sub(1) {
        m[(i, i + 1)] = 1.0;
    }
    for (j, &a) in row.iter().enumerate() {
        m[(d - 1, j)] = a;
    }
    m
}

/// A validated SIM internal model with F and Ψ0 precomputed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SimInternalModel {
    params: SimParams,
    f_row: [f64; MAX_IM_DIM],
    psi0: [f64; MAX_IM_DIM],
}

impl Default for SimInternalModel {
    fn default() -> Self {
        Self::new(SimParams::default()).expect("default parameters are valid")
    }
}

impl SimInternalModel {
    /// Validates `params`, computes F's last row and Ψ0.
    pub fn new(params: SimParams) -> Result<Self> {
        params.validate()?;
        let d = params.dim();
        let f = companion_row(&params.poles());
        let phi = phi_row(params.sigma0, params.harmonics());
        let mut f_row = [0.0; MAX_IM_DIM];
        let mut psi0 = [0.0; MAX_IM_DIM];
        for j in 0..d {
            f_row[j] = f[j];
            psi0[j] = phi[j] - f[j];
        }
        for (i, v) in f_row[..d].iter().chain(&psi0[..d]).enumerate() {
            check_finite(if i < d { "f_poles" } else { "sigma0" }, *v)?;
        }
        Ok(Self { params, f_row, psi0 })
    }

    pub fn params(&self) -> &SimParams {
        &self.params
    }

    /// d.
    pub fn dim(&self) -> usize {
        self.params.dim()
    }

    /// States per joint (ζ and ΔΨ̂).
    pub fn n_states(&self) -> usize {
        2 * self.dim()
    }

    /// Last row of F.
    pub fn f_row(&self) -> &[f64] {
        &self.f_row[..self.dim()]
    }

    /// Ψ0 (F + GΨ0 = Φ(σ0)).
    pub fn psi0(&self) -> &[f64] {
        &self.psi0[..self.dim()]
    }

    /// ϑ̂ = ė̂ + k ê.
    #[inline]
    pub fn theta_hat(&self, e_hat: f64, edot_hat: f64) -> f64 {
        edot_hat + self.params.k * e_hat
    }

    /// Whether adaptation is on at time t (t ≥ t_adapt).
    pub fn is_adapting(&self, t: f64) -> bool {
        t >= self.params.t_adapt
    }

    /// u = Ψ̂ζ − K_s sat(l, ϑ̂) from the per-joint state `x = [ζ, ΔΨ̂]`.
    #[inline]
    pub fn output(&self, x: &[f64], theta_hat: f64) -> f64 {
        let d = self.dim();
        let (zeta, dpsi) = (&x[..d], &x[d..2 * d]);
        let mut u = -self.params.k_s * theta_hat.clamp(-self.params.sat_level, self.params.sat_level);
        for j in 0..d {
            u += (self.psi0[j] + dpsi[j]) * zeta[j];
        }
        u
    }

    /// Derivatives of the per-joint state `x = [ζ, ΔΨ̂]` (2 d entries each, no allocation).
    #[inline]
    pub fn rhs(&self, x: &[f64], theta_hat: f64, adapting: bool, dx: &mut [f64]) {
        let d = self.dim();
        let p = &self.params;
        let s = theta_hat.clamp(-p.sat_level, p.sat_level);
        let zeta = &x[..d];
        let last = self.output(x, theta_hat) + self.f_row[..d].iter().zip(zeta).map(|(f, z)| f * z).sum::<f64>();
        dx[..d - 1].copy_from_slice(&zeta[1..d]);
        dx[d - 1] = last;
        let dpsi = &mut dx[d..2 * d];
        if !adapting || p.gamma == 0.0 {
            dpsi.fill(0.0);
            return;
        }
        let w = &p.weights[..d];
        let q: f64 = if p.normalised { zeta.iter().zip(w).map(|(z, w)| w * z * z).sum() } else { 0.0 };
        let c = -p.gamma * s / (p.mu + q);
        for j in 0..d {
            dpsi[j] = c * w[j] * zeta[j];
        }
    }

    /// Adapted frequencies (d/2, ascending) of F + GΨ̂ from ΔΨ̂ (see
    /// [`companion_frequencies_into`]).
    pub fn adapted_frequencies_into(&self, dpsi: &[f64], out: &mut [f64]) {
        let d = self.dim();
        let mut row = [0.0; MAX_IM_DIM];
        for j in 0..d {
            row[j] = self.f_row[j] + self.psi0[j] + dpsi[j];
        }
        companion_frequencies_into(&row[..d], out);
    }

    /// Ψ(σ) = row Φ(σ) − row F: the design row whose internal model has the frequencies
    /// σ·h_k (the frozen Ψ̂ of the stability check along the σ path).
    pub fn psi_for(&self, sigma: f64) -> Vec<f64> {
        phi_row(sigma, self.params.harmonics()).iter().zip(self.f_row()).map(|(p, f)| p - f).collect()
    }

    /// Linear averaging estimate of the adaptation rates (1/s, ascending, d of them) near
    /// the fixed point, for the steady-state input u_ss = Σ_k U_k cos(ω_k t + φ_k) given
    /// as `inputs` = [(ω_k, |U_k|)] (distinct ω_k > 0; with exact feedback linearisation
    /// u_ss = −ρ(w)).
    ///
    /// At a Ψ̂ whose F + GΨ̂ has the roots ±jω_k the loop passes an input perturbation
    /// Ψ̃ζ to s through T(jω_k) = 1/K_s exactly, so with ζ ≈ ζ_ss the averaged gradient is
    /// dΨ̃ᵀ/dt = −(γ/K_s) W R Ψ̃ᵀ / N, with the orbit average
    /// R = ⟨ζ_ss ζ_ssᵀ⟩ = ½ Σ_k |U_k|²/|P_F(jω_k)|² Re(v̄_k v_kᵀ), v_k = (1, jω_k, …, (jω_k)^{d−1}),
    /// and N = μ + tr(W R) (normalised; the ratio of averages) or μ (plain). The rates are
    /// the eigenvalues of (γ/(K_s N)) W^{1/2} R W^{1/2}: a direction that the input does not
    /// excite (fewer frequencies than d/2, or a ζ component |P_F| attenuates) has rate ≈ 0
    /// and is not identifiable in practice.
    pub fn averaged_rates(&self, inputs: &[(f64, f64)]) -> Vec<f64> {
        let (p, d) = (&self.params, self.dim());
        let mut r = DMatrix::<f64>::zeros(d, d);
        for &(omega, amp) in inputs {
            let lam = Complex::new(0.0, omega);
            let v: Vec<Complex<f64>> = (0..d).map(|k| lam.powi(k as i32)).collect();
            let pf = v.iter().zip(self.f_row()).fold(lam.powi(d as i32), |acc, (vk, a)| acc - vk * *a);
            let c = 0.5 * amp * amp / pf.norm_sqr();
            for i in 0..d {
                for j in 0..d {
                    r[(i, j)] += c * (v[i].conj() * v[j]).re;
                }
            }
        }
        let sw: Vec<f64> = p.weights[..d].iter().map(|w| w.sqrt()).collect();
        let m = DMatrix::from_fn(d, d, |i, j| sw[i] * r[(i, j)] * sw[j]);
        let n = p.mu + if p.normalised { m.trace() } else { 0.0 };
        let mut ev: Vec<f64> = (m * (p.gamma / (p.k_s * n))).symmetric_eigen().eigenvalues.iter().copied().collect();
        ev.sort_by(|a, b| a.total_cmp(b));
        ev
    }

    /// Per-state absolute-tolerance scales `[ζ…, ΔΨ̂…]`.
    pub fn tolerance_scale(&self, out: &mut [f64]) {
        let d = self.dim();
        out[..d].fill(self.params.tol_scale_zeta);
        out[d..2 * d].fill(self.params.tol_scale_psi);
    }
}

/// The SIM adaptive error-feedback controller, both joints: high-gain observer (SPEC 3.2),
/// [`SimInternalModel`] and its stabiliser. Per joint j the state block of 2 + 2d states
/// at offset j·(2 + 2d) is `[ê, ė̂, ζ_1 … ζ_d, ΔΨ̂_1 … ΔΨ̂_d]`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SimController {
    pub observer: HighGainObserver,
    pub internal_model: SimInternalModel,
}

impl SimController {
    /// Validated constructor.
    pub fn new(observer: HighGainObserver, internal_model: SimInternalModel) -> Result<Self> {
        observer.validate()?;
        Ok(Self { observer, internal_model })
    }

    /// States per joint, 2 + 2d.
    pub fn states_per_joint(&self) -> usize {
        OBSERVER_STATES + self.internal_model.n_states()
    }

    /// Controller states (both joints).
    pub fn n_states(&self) -> usize {
        2 * self.states_per_joint()
    }

    /// Names, e.g. `e_hat1, edot_hat1, zeta1_1, …, dpsi1_1, …`.
    pub fn state_names(&self) -> Vec<String> {
        let d = self.internal_model.dim();
        (1..=2)
            .flat_map(|j| {
                let mut v = vec![format!("e_hat{j}"), format!("edot_hat{j}")];
                v.extend((1..=d).map(|i| format!("zeta{j}_{i}")));
                v.extend((1..=d).map(|i| format!("dpsi{j}_{i}")));
                v
            })
            .collect()
    }

    /// Initial state: observer at `xhat0[j]`, ζ = 0, ΔΨ̂ = 0 (Ψ̂ = Ψ0).
    pub fn initial_state(&self, xhat0: [[f64; 2]; 2], x: &mut [f64]) {
        let n = self.states_per_joint();
        x.fill(0.0);
        for (j, xh) in xhat0.iter().enumerate() {
            x[j * n..j * n + 2].copy_from_slice(xh);
        }
    }

    fn theta_hat(&self, xhat: [f64; 2]) -> f64 {
        let s = self.observer.saturated(xhat);
        self.internal_model.theta_hat(s[0], s[1])
    }

    /// Controller-state derivatives from the measured errors e = θ − θ_r (no allocation).
    pub fn rhs(&self, x: &[f64], e: [f64; 2], adapting: bool, dx: &mut [f64]) {
        let n = self.states_per_joint();
        for (j, &ej) in e.iter().enumerate() {
            let (xj, dxj) = (&x[j * n..(j + 1) * n], &mut dx[j * n..(j + 1) * n]);
            let xhat = [xj[0], xj[1]];
            dxj[..2].copy_from_slice(&self.observer.rhs(xhat, ej));
            self.internal_model.rhs(&xj[2..], self.theta_hat(xhat), adapting, &mut dxj[2..]);
        }
    }

    /// ν0 per joint (ν = ν0 − ka θ̈): u + (1 + ka) θ̈_r, u = Ψ̂ζ − K_s sat(l, ϑ̂).
    pub fn known_part(&self, x: &[f64], r_acc: [f64; 2]) -> [f64; 2] {
        let n = self.states_per_joint();
        let ka = self.accel_coeff();
        [0, 1].map(|j| {
            let xj = &x[j * n..(j + 1) * n];
            self.internal_model.output(&xj[2..], self.theta_hat([xj[0], xj[1]])) + (1.0 + ka) * r_acc[j]
        })
    }

    /// The coefficient of θ̈ in ν = ν0 − ka θ̈.
    pub fn accel_coeff(&self) -> f64 {
        self.internal_model.params().ka
    }

    /// Adapted frequencies, d/2 per joint (joint 1 then joint 2, each ascending).
    pub fn adapted_frequencies_into(&self, x: &[f64], out: &mut [f64]) {
        let (n, d) = (self.states_per_joint(), self.internal_model.dim());
        for j in 0..2 {
            let dpsi = &x[j * n + 2 + d..(j + 1) * n];
            self.internal_model.adapted_frequencies_into(dpsi, &mut out[j * d / 2..(j + 1) * d / 2]);
        }
    }

    /// Absolute-tolerance scales of the states (observer 1, then the model's own).
    pub fn tolerance_scale(&self, out: &mut [f64]) {
        let n = self.states_per_joint();
        for j in 0..2 {
            out[j * n..j * n + 2].fill(1.0);
            self.internal_model.tolerance_scale(&mut out[j * n + 2..(j + 1) * n]);
        }
    }

    /// The nominal per-joint loop (see [`super::linear_check`]).
    pub fn joint_loop(&self) -> JointLoop {
        let im = &self.internal_model;
        let (p, d) = (im.params(), im.dim());
        let mut b_u = vec![0.0; d];
        b_u[d - 1] = 1.0;
        JointLoop {
            observer: self.observer,
            k: p.k,
            ka: p.ka,
            c_e: -p.k_s * p.k,
            c_edot: -p.k_s,
            a_fixed: companion_matrix(im.f_row()),
            psi_in_a: false,
            b_theta: vec![0.0; d],
            b_u,
        }
    }

    /// Linear stability of the nominal loop at σ0 and along the σ path through the
    /// scheduled `sigmas`, with Ψ frozen at Ψ(σ) (see [`SimInternalModel::psi_for`]).
    pub fn linear_stability(&self, sigmas: &[f64]) -> StabilityCheck {
        let l = self.joint_loop();
        let im = &self.internal_model;
        StabilityCheck::along(&sigma_path(im.params().sigma0, sigmas), |s| l.max_real_part(&im.psi_for(s)))
    }
}

/// Named SIM designs (observer + internal model; chosen on the linear loop, measured in
/// `benchmarks/results/adaptive_sim.md`). All: one frequency, k = 1, ka = 1, l = 1,
/// normalised gradient, μ = 1e-6, t_adapt = 4 s, observer c0 = 2, c1 = 3.
impl SimController {
    /// Case 1 (σ 1 → 2): g = 50, σ0 = 1, F poles −3, −4, K_s = 20, γ = 60, W = I.
    pub fn design_case1() -> Self {
        Self::default_with(50.0, SimParams::default())
    }

    /// Case 2 (σ 10 → 40): g = 100, σ0 = 10, F poles −10 ± 10j, K_s = 50, γ = 200,
    /// W = diag(1600, 1) (balances ζ1 against ζ2 = ζ̇1 at σ = 40).
    pub fn design_case2() -> Self {
        let mut p = SimParams::new(&[1.0], &[[-10.0, 10.0]]).expect("valid");
        p.sigma0 = 10.0;
        p.k_s = 50.0;
        p.gamma = 200.0;
        p.weights[0] = 1600.0;
        Self::default_with(100.0, p)
    }

    /// Case 1 behind the paper's g = 10 observer: F poles −0.5 ± 1j, K_s = 20, γ = 30.
    pub fn design_g10() -> Self {
        let mut p = SimParams::new(&[1.0], &[[-0.5, 1.0]]).expect("valid");
        p.gamma = 30.0;
        Self::default_with(10.0, p)
    }

    /// The identifiability design (σ 1 → 2, disturbance with a 10σ harmonic of relative
    /// amplitude 0.5): a (σ, 10σ) model, harmonics [1, 10], σ0 = 1, g = 100, F poles
    /// −5, −8, −10, −12, K_s = 80, k = 2, γ = 320, W = diag(1, 0.1, 0.025, 5e-5),
    /// μ = 1e-12 (ζ ~ 1e-5). Why ([`SimInternalModel::averaged_rates`]): the 10σ part of ζ
    /// is the input's divided by |P_F(j10σ)|, so F poles near 10σ keep
    /// |P_F(j20)/P_F(j2)| at 42 (poles −2…−5: 696), and W balances the averaged gradient:
    /// slowest rate 0.48 s⁻¹ of the four, which add up to γ/K_s = 4 (the same F with
    /// W = I: 2.5e-4 s⁻¹; poles −2…−5, W = I, γ/K_s = 0.5: 2e-5 s⁻¹). Holding a 20 rad/s
    /// internal model needs crossover above 20 rad/s, hence g = 100: behind g = 50 or 70
    /// the linear check is unstable. Measured in `benchmarks/results/adaptive_sim.md`.
    pub fn design_harmonic() -> Self {
        let mut p = SimParams::new(&[1.0, 10.0], &[[-5.0, 0.0], [-8.0, 0.0], [-10.0, 0.0], [-12.0, 0.0]]).expect("valid");
        p.k = 2.0;
        p.k_s = 80.0;
        p.gamma = 320.0;
        p.mu = 1e-12;
        p.weights[..4].copy_from_slice(&[1.0, 0.1, 0.025, 5e-5]);
        Self::default_with(100.0, p)
    }

    fn default_with(g: f64, p: SimParams) -> Self {
        let observer = HighGainObserver { g, ..Default::default() };
        Self::new(observer, SimInternalModel::new(p).expect("valid design")).expect("valid design")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn field<T: std::fmt::Debug>(r: Result<T>) -> String {
        match r.unwrap_err() {
            FlexError::InvalidParameter { field, .. } | FlexError::Shape { field, .. } => field,
            e => panic!("{e:?}"),
        }
    }

    #[test]
    fn f_has_the_given_poles_including_complex_pairs() {
        let p = SimParams::new(&[1.0, 10.0], &[[-1.0, 2.0], [-3.0, 0.0], [-5.0, 0.0]]).unwrap();
        let im = SimInternalModel::new(p).unwrap();
        // (λ² + 2λ + 5)(λ + 3)(λ + 5) = λ⁴ + 10λ³ + 36λ² + 70λ + 75
        assert_eq!(im.f_row(), &[-75.0, -70.0, -36.0, -10.0]);
        // F + GΨ0 = Φ(1): (λ² + 1)(λ² + 100) = λ⁴ + 101λ² + 100 → row (−100, 0, −101, 0)
        let sum: Vec<f64> = im.f_row().iter().zip(im.psi0()).map(|(a, b)| a + b).collect();
        assert_eq!(sum, vec![-100.0, 0.0, -101.0, 0.0]);
        let mut f = [0.0; 2];
        im.adapted_frequencies_into(&[0.0; 4], &mut f);
        assert!((f[0] - 1.0).abs() < 1e-12 && (f[1] - 10.0).abs() < 1e-11, "{f:?}");
        // one frequency: F + GΨ0 = [[0, 1], [−σ0², 0]]
        let one = SimInternalModel::new(SimParams { sigma0: 3.0, ..SimParams::default() }).unwrap();
        assert_eq!(one.f_row(), &[-12.0, -7.0]);
        assert_eq!(one.psi0(), &[12.0 - 9.0, 7.0]);
        let mut f = [0.0];
        one.adapted_frequencies_into(&[0.0, 0.0], &mut f);
        assert!((f[0] - 3.0).abs() < 1e-12);
        // Ψ(σ) moves the pair to σ
        let psi = one.psi_for(2.0);
        let dpsi: Vec<f64> = psi.iter().zip(one.psi0()).map(|(a, b)| a - b).collect();
        one.adapted_frequencies_into(&dpsi, &mut f);
        assert!((f[0] - 2.0).abs() < 1e-12);
    }

    #[test]
    fn rhs_is_the_filter_of_the_applied_control() {
        let p = SimParams { normalised: false, mu: 1.0, gamma: 2.0, weights: [1.0, 3.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0], ..SimParams::default() };
        let im = SimInternalModel::new(p).unwrap();
        let x = [0.1, -0.2, 0.5, -0.25];
        let th = 0.3;
        let u = im.output(&x, th);
        let psi = [im.psi0()[0] + 0.5, im.psi0()[1] - 0.25];
        assert!((u - (psi[0] * 0.1 - psi[1] * 0.2 - 20.0 * 0.3)).abs() < 1e-14);
        let mut dx = [0.0; 4];
        im.rhs(&x, th, true, &mut dx);
        // ζ̇ = Fζ + G u
        assert_eq!(dx[0], -0.2);
        assert!((dx[1] - (-12.0 * 0.1 + 7.0 * 0.2 + u)).abs() < 1e-14);
        assert!((dx[2] - (-2.0 * 0.3 * 0.1)).abs() < 1e-15 && (dx[3] - (-2.0 * 0.3 * 3.0 * -0.2)).abs() < 1e-15);
        // saturated s; not adapting → frozen
        im.rhs(&x, 5.0, false, &mut dx);
        assert_eq!(&dx[2..], &[0.0, 0.0]);
        assert!((im.output(&x, 5.0) - (psi[0] * 0.1 - psi[1] * 0.2 - 20.0)).abs() < 1e-14);
        // normalised: −γ s Wζ/(μ + ζᵀWζ)
        let n = SimInternalModel::new(SimParams { normalised: true, mu: 0.01, ..p }).unwrap();
        n.rhs(&x, th, true, &mut dx);
        let q = 0.01 + 0.01 + 3.0 * 0.04;
        assert!((dx[2] + 2.0 * 0.3 * 0.1 / q).abs() < 1e-14);
    }

    /// One frequency with W = diag(σ², 1): ζ_ssᵀWζ_ss is constant on the orbit, R W has
    /// the double eigenvalue a²σ²/2 (a = |U|/|P_F(jσ)|), so both rates are
    /// (γ/K_s) a²σ²/(2(μ + a²σ²)); a second frequency that the input lacks leaves two
    /// rates at 0.
    #[test]
    fn averaged_rates_match_the_single_sinusoid_closed_form() {
        let (sigma, amp) = (2.0, 0.3);
        let mut p = SimParams { gamma: 7.0, mu: 1e-4, ..SimParams::default() };
        p.weights[0] = sigma * sigma;
        let im = SimInternalModel::new(p).unwrap();
        let a2 = amp * amp / ((9.0 + sigma * sigma) * (16.0 + sigma * sigma)); // |P_F(jσ)|², poles −3, −4
        let q = a2 * sigma * sigma;
        let want = p.gamma / p.k_s * q / (2.0 * (p.mu + q));
        for r in im.averaged_rates(&[(sigma, amp)]) {
            assert!((r / want - 1.0).abs() < 1e-12, "{r} vs {want}");
        }
        let two = SimInternalModel::new(SimParams::new(&[1.0, 10.0], &[[-1.0, 0.0], [-2.0, 0.0], [-3.0, 0.0], [-4.0, 0.0]]).unwrap()).unwrap();
        let r = two.averaged_rates(&[(sigma, amp)]);
        assert!(r[0].abs() < 1e-12 * r[3] && r[1].abs() < 1e-12 * r[3] && r[2] > 0.0, "{r:?}");
    }

    #[test]
    fn validation_names_the_field() {
        let d = SimParams::default();
        assert_eq!(field(SimParams::new(&[], &[])), "harmonics");
        assert_eq!(field(SimParams::new(&[1.0, 1.0], &[[-1.0, 1.0], [-2.0, 1.0]])), "harmonics[1]");
        assert_eq!(field(SimParams::new(&[1.0], &[[-1.0, 0.0]])), "f_poles");
        assert_eq!(field(SimParams::new(&[1.0], &[[0.5, 1.0]])), "f_poles[0]");
        assert_eq!(field(SimParams::new(&[1.0], &[[-1.0, -1.0]])), "f_poles[0]");
        assert_eq!(field(SimInternalModel::new(SimParams { k_s: 0.0, ..d })), "k_s");
        assert_eq!(field(SimInternalModel::new(SimParams { mu: 0.0, ..d })), "mu");
        assert_eq!(field(SimInternalModel::new(SimParams { gamma: f64::NAN, ..d })), "gamma");
        assert_eq!(field(SimInternalModel::new(SimParams { t_adapt: -1.0, ..d })), "t_adapt");
        assert_eq!(field(SimInternalModel::new(SimParams { tol_scale_psi: 0.0, ..d })), "tol_scale_psi");
        let mut w = d;
        w.weights[1] = -1.0;
        assert_eq!(field(SimInternalModel::new(w)), "weights[1]");
    }
}
