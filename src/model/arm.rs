//! One arm's kinematics and dynamics: a read-only [`ArmModel`] and a reusable [`ArmData`]
//! workspace (Pinocchio's Model/Data split). All quantities are in world coordinates
//! ("world-aligned"); Jacobians map q̇ to the mixed velocity [ᵂṗ; ᵂω] of a body-fixed point
//! (eq 2.12). Nothing here allocates.

use super::description::{ArmDescription, Inertia, NJ};
use super::spatial::{axis_angle, Pose};
use nalgebra::{Matrix3, SMatrix, SVector, Vector3, Vector6};

pub type VecJ = SVector<f64, NJ>;
pub type MatJ = SMatrix<f64, NJ, NJ>;
/// 6×7 frame Jacobian, linear rows first.
pub type Jac = SMatrix<f64, 6, NJ>;

/// Index of the link that carries the pad (link 7) and of the direction-task link (link 4).
pub const PAD_LINK: usize = NJ - 1;
pub const LINK4: usize = 3;

/// Constant description of one mounted arm.
#[derive(Clone, Debug)]
pub struct ArmModel {
    /// world_from_base (the mounting on the torso).
    pub base: Pose,
    /// parent_from_joint at q = 0, per joint.
    pub origins: [Pose; NJ],
    /// Joint axes in the child link frame.
    pub axes: [Vector3<f64>; NJ],
    /// Link inertias in the link frames; link 7 includes the pad.
    pub inertias: [Inertia; NJ],
    pub lower: [f64; NJ],
    pub upper: [f64; NJ],
    pub max_velocity: [f64; NJ],
    pub max_torque: [f64; NJ],
    /// link7_from_pad (pad frame: centre of the contact face, z = outward normal).
    pub pad: Pose,
    /// Gravity acceleration in the world (m/s²).
    pub gravity: Vector3<f64>,
}

/// Workspace and results of one arm (one per arm, reused every control step).
#[derive(Clone, Debug)]
pub struct ArmData {
    /// world_from_link_i.
    pub o_m: [Pose; NJ],
    /// Joint axes in the world.
    pub z: [Vector3<f64>; NJ],
    /// Angular velocity of link i (world).
    pub omega: [Vector3<f64>; NJ],
    /// Velocity of the origin of link i (world).
    pub v: [Vector3<f64>; NJ],
    /// Angular acceleration of link i for q̈ = 0 (the J̇q̇ part).
    pub domega_bias: [Vector3<f64>; NJ],
    /// Acceleration of the origin of link i for q̈ = 0, without gravity.
    pub a_bias: [Vector3<f64>; NJ],
    /// Joint-space mass matrix M(q).
    pub mass_matrix: MatJ,
    /// Nonlinear effects h(q, q̇) = C(q, q̇) q̇ + G(q).
    pub nle: VecJ,
    /// Gravity torques G(q).
    pub gravity: VecJ,
}

impl Default for ArmData {
    fn default() -> Self {
        let z3 = [Vector3::zeros(); NJ];
        Self {
            o_m: [Pose::IDENTITY; NJ],
            z: z3,
            omega: z3,
            v: z3,
            domega_bias: z3,
            a_bias: z3,
            mass_matrix: MatJ::zeros(),
            nle: VecJ::zeros(),
            gravity: VecJ::zeros(),
        }
    }
}

impl ArmModel {
    pub fn new(desc: &ArmDescription, base: Pose, gravity: Vector3<f64>) -> ArmModel {
        let mut m = ArmModel {
            base,
            origins: [Pose::IDENTITY; NJ],
            axes: [Vector3::zeros(); NJ],
            inertias: [Inertia::ZERO; NJ],
            lower: [0.0; NJ],
            upper: [0.0; NJ],
            max_velocity: [0.0; NJ],
            max_torque: [0.0; NJ],
            pad: desc.pad.mount,
            gravity,
        };
        for (i, j) in desc.joints.iter().enumerate() {
            m.origins[i] = j.origin;
            m.axes[i] = j.axis;
            m.inertias[i] = j.link;
            m.lower[i] = j.lower;
            m.upper[i] = j.upper;
            m.max_velocity[i] = j.max_velocity;
            m.max_torque[i] = j.max_torque;
        }
        m.inertias[PAD_LINK] = desc.link7_with_pad();
        m
    }

    /// Forward kinematics of every link frame (fills `o_m` and `z`).
    pub fn forward_kinematics(&self, d: &mut ArmData, q: &VecJ) {
        let mut parent = self.base;
        for i in 0..NJ {
            let joint = parent.compose(&self.origins[i]);
            let x = Pose::new(joint.r * axis_angle(&self.axes[i], q[i]), joint.p);
            d.z[i] = x.r * self.axes[i];
            d.o_m[i] = x;
            parent = x;
        }
    }

    /// Link velocities and the q̈ = 0 accelerations (needs `forward_kinematics` first).
    pub fn forward_velocity(&self, d: &mut ArmData, dq: &VecJ) {
        let mut w = Vector3::zeros();
        let mut v = Vector3::zeros();
        let mut dw = Vector3::zeros();
        let mut a = Vector3::zeros();
        let mut o_prev = self.base.p;
        for i in 0..NJ {
            let r = d.o_m[i].p - o_prev;
            v += w.cross(&r);
            a += dw.cross(&r) + w.cross(&w.cross(&r));
            let wz = d.z[i] * dq[i];
            dw += w.cross(&wz);
            w += wz;
            d.omega[i] = w;
            d.v[i] = v;
            d.domega_bias[i] = dw;
            d.a_bias[i] = a;
            o_prev = d.o_m[i].p;
        }
    }

    /// World pose of a frame fixed to `link` (link_from_frame = `placement`).
    #[inline]
    pub fn frame_pose(&self, d: &ArmData, link: usize, placement: &Pose) -> Pose {
        d.o_m[link].compose(placement)
    }

    /// World pose of the pad frame.
    #[inline]
    pub fn pad_pose(&self, d: &ArmData) -> Pose {
        d.o_m[PAD_LINK].compose(&self.pad)
    }

    /// World-aligned Jacobian (6×7, linear rows first) of the point `p` (world coordinates)
    /// rigidly attached to `link` (eq 2.15, mixed velocity of eq 2.12).
    pub fn point_jacobian(&self, d: &ArmData, link: usize, p: &Vector3<f64>, j: &mut Jac) {
        j.fill(0.0);
        for c in 0..=link {
            let z = d.z[c];
            let lin = z.cross(&(p - d.o_m[c].p));
            j[(0, c)] = lin.x;
            j[(1, c)] = lin.y;
            j[(2, c)] = lin.z;
            j[(3, c)] = z.x;
            j[(4, c)] = z.y;
            j[(5, c)] = z.z;
        }
    }

    /// J̇q̇ of the point `p` on `link`: [ᵂp̈; ᵂω̇] at q̈ = 0 (needs `forward_velocity`).
    pub fn point_jdot_qdot(&self, d: &ArmData, link: usize, p: &Vector3<f64>) -> Vector6<f64> {
        let r = p - d.o_m[link].p;
        let w = d.omega[link];
        let dw = d.domega_bias[link];
        let a = d.a_bias[link] + dw.cross(&r) + w.cross(&w.cross(&r));
        Vector6::new(a.x, a.y, a.z, dw.x, dw.y, dw.z)
    }

    /// Velocity [ᵂṗ; ᵂω] of the point `p` on `link` (needs `forward_velocity`).
    pub fn point_velocity(&self, d: &ArmData, link: usize, p: &Vector3<f64>) -> Vector6<f64> {
        let w = d.omega[link];
        let v = d.v[link] + w.cross(&(p - d.o_m[link].p));
        Vector6::new(v.x, v.y, v.z, w.x, w.y, w.z)
    }

    /// Recursive Newton–Euler: τ = M(q) q̈ + C(q, q̇) q̇ + G(q) (G only if `with_gravity`).
    /// Needs `forward_kinematics` at q.
    pub fn rnea(&self, d: &ArmData, dq: &VecJ, ddq: &VecJ, with_gravity: bool) -> VecJ {
        let mut f_lin = [Vector3::zeros(); NJ];
        let mut f_ang = [Vector3::zeros(); NJ];
        let mut w = Vector3::zeros();
        let mut dw = Vector3::zeros();
        let mut a = if with_gravity {
            -self.gravity
        } else {
            Vector3::zeros()
        };
        let mut o_prev = self.base.p;
        for i in 0..NJ {
            let x = &d.o_m[i];
            let r = x.p - o_prev;
            a += dw.cross(&r) + w.cross(&w.cross(&r));
            let wz = d.z[i] * dq[i];
            dw += d.z[i] * ddq[i] + w.cross(&wz);
            w += wz;
            let inr = &self.inertias[i];
            let c = x.r * inr.com;
            let a_c = a + dw.cross(&c) + w.cross(&w.cross(&c));
            let iw: Matrix3<f64> = x.r * inr.inertia * x.r.transpose();
            f_lin[i] = a_c * inr.mass;
            // moment about the link origin
            f_ang[i] = iw * dw + w.cross(&(iw * w)) + c.cross(&f_lin[i]);
            o_prev = x.p;
        }
        let mut tau = VecJ::zeros();
        let mut fl = Vector3::zeros();
        let mut fa = Vector3::zeros();
        for i in (0..NJ).rev() {
            if i + 1 < NJ {
                let r = d.o_m[i + 1].p - d.o_m[i].p;
                fa += r.cross(&fl);
            }
            fl += f_lin[i];
            fa += f_ang[i];
            tau[i] = d.z[i].dot(&fa);
        }
        tau
    }

    /// Composite-rigid-body mass matrix M(q) (needs `forward_kinematics`).
    pub fn crba(&self, d: &ArmData, m: &mut MatJ) {
        // composite inertia of links i..n in world coordinates
        let mut comp = Inertia::ZERO;
        for i in (0..NJ).rev() {
            let x = &d.o_m[i];
            let li = self.inertias[i].transformed(x);
            comp = if comp.mass > 0.0 {
                comp.combined(&li)
            } else {
                li
            };
            // momentum of the composite body for a unit rotation about joint i
            let zi = d.z[i];
            let lin = zi.cross(&(comp.com - x.p)) * comp.mass;
            let ang_c = comp.inertia * zi;
            for j in 0..=i {
                let oj = d.o_m[j].p;
                let h = ang_c + (comp.com - oj).cross(&lin);
                let mij = d.z[j].dot(&h);
                m[(i, j)] = mij;
                m[(j, i)] = mij;
            }
        }
    }

    /// Everything the controller needs once per step: FK, velocities, M, h, G.
    pub fn update(&self, d: &mut ArmData, q: &VecJ, dq: &VecJ) {
        self.forward_kinematics(d, q);
        self.forward_velocity(d, dq);
        let mut m = MatJ::zeros();
        self.crba(d, &mut m);
        d.mass_matrix = m;
        let zero = VecJ::zeros();
        d.nle = self.rnea(d, dq, &zero, true);
        d.gravity = self.rnea(d, &zero, &zero, true);
    }

    /// Total mechanical energy (kinetic + potential) of the arm (needs `forward_kinematics`).
    pub fn energy(&self, d: &ArmData, dq: &VecJ) -> f64 {
        let mut m = MatJ::zeros();
        self.crba(d, &mut m);
        let kinetic = 0.5 * dq.dot(&(m * dq));
        let mut potential = 0.0;
        for i in 0..NJ {
            let c = d.o_m[i].transform_point(&self.inertias[i].com);
            potential -= self.inertias[i].mass * self.gravity.dot(&c);
        }
        kinetic + potential
    }
}
