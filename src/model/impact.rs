//! The rigid inelastic impact map of the combined arms + box system (controller model),
//! torque-compensated and stepped: the pad–box contacts in contact stick,
//! ν⁺ = (I − M⁻¹Jᵀ(J M⁻¹ Jᵀ)⁻¹ J)(ν⁻ + M⁻¹(τ − h)Δt), with ν = [q̇₁; q̇₂; ν_box] and J the
//! relative 6D twist of each pad frame with respect to the box-fixed frame at the same place.

use super::arm::{ArmData, Jac, VecJ, PAD_LINK};
use super::spatial::Pose;
use super::Data;
use super::Model;
use nalgebra::{SMatrix, SVector, Vector3};

/// Generalised velocity dimension: 7 + 7 + 6.
pub const NV: usize = 20;
pub type VecV = SVector<f64, NV>;
/// A 20 × 20 matrix on ν (the jump operators).
pub type MatV = SMatrix<f64, NV, NV>;

/// The torque-compensated map of a step (van Steen et al., IEEE T-RO 2024; the discrete
/// constrained dynamics): ν_{k+1} = P_{k+1}(ν_k + M_k⁻¹(τ_k − h_k)Δt) is
/// `now.project(&before.free_step(ν_k, τ_k, Δt), contact_{k+1})`.
///
/// The combined system at a state: mass matrix M, bias h (arms: C q̇ + g; box:
/// [−m g; ω × ᵂI ω]) and the 12 × 20 pad–box relative-twist Jacobian J (rows 6a..6a+6: pad
/// `a`), all from the controller model.
#[derive(Clone)]
pub struct ImpactSystem {
    pub m: SMatrix<f64, NV, NV>,
    pub h: VecV,
    pub j: SMatrix<f64, 12, NV>,
}

impl ImpactSystem {
    /// The system at joint angles `q` (with joint velocities `dq` for the arms' bias) and the
    /// box pose and angular velocity.
    pub fn at(
        model: &Model,
        q: &[VecJ; 2],
        dq: &[VecJ; 2],
        box_pose: &Pose,
        box_angvel: &Vector3<f64>,
    ) -> ImpactSystem {
        let mut s = ImpactSystem::zeros();
        let mut d = ArmData::default();
        let mut jp = Jac::zeros();
        for a in 0..2 {
            let arm = &model.arms[a];
            arm.forward_kinematics(&mut d, &q[a]);
            let mut m = super::MatJ::zeros();
            arm.crba(&d, &mut m);
            s.m.fixed_view_mut::<7, 7>(7 * a, 7 * a).copy_from(&m);
            s.h.fixed_rows_mut::<7>(7 * a)
                .copy_from(&arm.rnea(&d, &dq[a], &VecJ::zeros(), true));
            s.pad_rows(model, a, &d, box_pose, &mut jp);
        }
        s.box_block(model, box_pose, box_angvel);
        s
    }

    /// All blocks zero (filled by [`ImpactSystem::at`] and [`ImpactSystem::from_data`]).
    fn zeros() -> ImpactSystem {
        ImpactSystem {
            m: SMatrix::zeros(),
            h: VecV::zeros(),
            j: SMatrix::zeros(),
        }
    }

    /// Arm a's 6 rows of J: the pad frame's twist minus the box's at the same point.
    fn pad_rows(&mut self, model: &Model, a: usize, d: &ArmData, box_pose: &Pose, jp: &mut Jac) {
        let arm = &model.arms[a];
        let pad = arm.pad_pose(d);
        arm.point_jacobian(d, PAD_LINK, &pad.p, jp);
        self.j.fixed_view_mut::<6, 7>(6 * a, 7 * a).copy_from(jp);
        let jb = model.box_body.point_jacobian(box_pose, &pad.p);
        self.j.fixed_view_mut::<6, 6>(6 * a, 14).copy_from(&(-jb));
    }

    /// The box's blocks of M and h (a free rigid body).
    fn box_block(&mut self, model: &Model, box_pose: &Pose, box_angvel: &Vector3<f64>) {
        self.m
            .fixed_view_mut::<6, 6>(14, 14)
            .copy_from(&model.box_body.mass_matrix(box_pose));
        self.h
            .fixed_rows_mut::<6>(14)
            .copy_from(&model.box_body.bias(box_pose, box_angvel));
    }

    /// The system from a controller workspace already updated at the arms' joint state
    /// ([`Model::update`]: M and h are read from it, not recomputed) and the box pose and
    /// angular velocity; the same matrices as [`ImpactSystem::at`] without the second FK and
    /// CRBA.
    pub fn from_data(
        model: &Model,
        data: &Data,
        box_pose: &Pose,
        box_angvel: &Vector3<f64>,
    ) -> ImpactSystem {
        let mut s = ImpactSystem::zeros();
        let mut jp = Jac::zeros();
        for a in 0..2 {
            let d = &data.arms[a];
            s.m.fixed_view_mut::<7, 7>(7 * a, 7 * a)
                .copy_from(&d.mass_matrix);
            s.h.fixed_rows_mut::<7>(7 * a).copy_from(&d.nle);
            s.pad_rows(model, a, d, box_pose, &mut jp);
        }
        s.box_block(model, box_pose, box_angvel);
        s
    }

    /// The jump operators of an inelastic impact of the pads in `contact`:
    /// G = M⁻¹Jᵀ(J M⁻¹ Jᵀ)⁻¹J and H = Jᵀ(J M⁻¹ Jᵀ)⁻¹J = M G (J: the rows of those pads), so that
    /// the impact maps ν⁻ to ν⁺ = ν⁻ − G ν⁻ ([`ImpactSystem::project`]) and its generalised
    /// impulse is Jᵀ Λ = −H ν⁻. Zero for no contact; `None` if M or J M⁻¹ Jᵀ is singular.
    pub fn jump_operators(&self, contact: [bool; 2]) -> Option<(MatV, MatV)> {
        match contact {
            [false, false] => Some((MatV::zeros(), MatV::zeros())),
            [true, true] => self.jump_rows(&self.j),
            [a0, _] => {
                let a = if a0 { 0 } else { 1 };
                self.jump_rows(&self.j.fixed_rows::<6>(6 * a).into_owned())
            }
        }
    }

    /// G and H for the constraint rows `j` (the factorisations of [`Self::project_rows`]).
    fn jump_rows<const R: usize>(&self, j: &SMatrix<f64, R, NV>) -> Option<(MatV, MatV)> {
        let minv = self.m.cholesky()?.inverse();
        let minv_jt = minv * j.transpose();
        let jmj = j * minv_jt;
        // X = (J M⁻¹ Jᵀ)⁻¹ J
        let x = jmj.cholesky()?.solve(j);
        Some((minv_jt * x, j.transpose() * x))
    }

    /// The unconstrained velocity one step later, ν + M⁻¹(τ − h) Δt (`tau`: the arms' joint
    /// torques; the box is unactuated). `None` if M is singular.
    pub fn free_step(&self, nu: &VecV, tau: &[VecJ; 2], dt: f64) -> Option<VecV> {
        let mut f = -self.h;
        for (a, t) in tau.iter().enumerate() {
            let mut rows = f.fixed_rows_mut::<7>(7 * a);
            rows += t;
        }
        Some(nu + self.m.cholesky()?.solve(&f) * dt)
    }

    /// The rigid inelastic projection P v, P = I − M⁻¹Jᵀ(J M⁻¹ Jᵀ)⁻¹J, over the rows of the
    /// pads in `contact` (sticking: the pad's twist equals the box's at the pad). `None` if
    /// M or J M⁻¹ Jᵀ is singular.
    pub fn project(&self, v: &VecV, contact: [bool; 2]) -> Option<VecV> {
        match contact {
            [false, false] => Some(*v),
            [true, true] => self.project_rows(&self.j, v),
            [a0, _] => {
                let a = if a0 { 0 } else { 1 };
                self.project_rows(&self.j.fixed_rows::<6>(6 * a).into_owned(), v)
            }
        }
    }

    /// P v for the constraint rows `j` (fixed size: no allocation).
    fn project_rows<const R: usize>(&self, j: &SMatrix<f64, R, NV>, v: &VecV) -> Option<VecV> {
        let minv = self.m.cholesky()?.inverse();
        let jmj = j * minv * j.transpose();
        let lam = jmj.cholesky()?.solve(&(j * v));
        Some(v - minv * j.transpose() * lam)
    }

    /// The kinetic-energy norm ‖v‖_M = √(vᵀ M v) (J^½ for a velocity difference).
    pub fn energy_norm(&self, v: &VecV) -> f64 {
        v.dot(&(self.m * v)).max(0.0).sqrt()
    }
}

/// The generalised velocity ν = [q̇₁; q̇₂; v_box; ω_box].
pub fn generalized_velocity(
    dq: &[VecJ; 2],
    box_linvel: &Vector3<f64>,
    box_angvel: &Vector3<f64>,
) -> VecV {
    let mut nu = VecV::zeros();
    for (a, d) in dq.iter().enumerate() {
        nu.fixed_rows_mut::<7>(7 * a).copy_from(d);
    }
    nu.fixed_rows_mut::<3>(14).copy_from(box_linvel);
    nu.fixed_rows_mut::<3>(17).copy_from(box_angvel);
    nu
}
