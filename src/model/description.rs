//! Robot description: the KUKA LWR 4+ arm with its pad, parsed from the URDF in `assets/`.
//!
//! The same description builds the plant (the physics engine) and the controller's model, so no
//! parameter is typed twice. The URDF is compiled into the binary (`include_str!`): the
//! program never reads files outside the repository at run time.

use super::spatial::Pose;
use nalgebra::{Matrix3, Vector3};
use thiserror::Error;

/// Number of joints of one arm.
pub const NJ: usize = 7;

/// The default arm URDF (0.20 m aluminium pad on the flange).
pub const DEFAULT_URDF: &str = include_str!("../../assets/kuka_lwr4p.urdf");

#[derive(Debug, Error)]
pub enum DescriptionError {
    #[error("URDF parse error: {0}")]
    Parse(String),
    #[error("URDF structure: {0}")]
    Structure(String),
    #[error("invalid pad side {0} m: expected a finite value in (0.02, 0.60]")]
    PadSide(f64),
}

/// Mass, centre of mass and inertia about the centre of mass (in the body's axes).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Inertia {
    pub mass: f64,
    pub com: Vector3<f64>,
    pub inertia: Matrix3<f64>,
}

impl Inertia {
    pub const ZERO: Inertia = Inertia {
        mass: 0.0,
        com: Vector3::new(0.0, 0.0, 0.0),
        inertia: Matrix3::new(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0),
    };

    /// Express this inertia in a parent frame: `parent_from_self` places it.
    pub fn transformed(&self, parent_from_self: &Pose) -> Inertia {
        Inertia {
            mass: self.mass,
            com: parent_from_self.transform_point(&self.com),
            inertia: parent_from_self.r * self.inertia * parent_from_self.r.transpose(),
        }
    }

    /// Sum of two inertias expressed in the same frame (parallel-axis theorem).
    pub fn combined(&self, other: &Inertia) -> Inertia {
        let m = self.mass + other.mass;
        if m <= 0.0 {
            return Inertia::ZERO;
        }
        let com = (self.com * self.mass + other.com * other.mass) / m;
        let shift = |i: &Inertia| {
            let d = i.com - com;
            i.inertia + (Matrix3::identity() * d.dot(&d) - d * d.transpose()) * i.mass
        };
        Inertia {
            mass: m,
            com,
            inertia: shift(self) + shift(other),
        }
    }
}

/// One revolute joint and the link it carries.
#[derive(Clone, Debug)]
pub struct JointDesc {
    pub name: String,
    /// parent_link_from_joint at q = 0 (URDF `<origin>`).
    pub origin: Pose,
    /// Unit rotation axis in the child link frame.
    pub axis: Vector3<f64>,
    pub lower: f64,
    pub upper: f64,
    pub max_velocity: f64,
    pub max_torque: f64,
    /// Inertia of the child link, in the child link frame (the pad is NOT included).
    pub link: Inertia,
}

/// The square pad fixed to the flange (link 7).
#[derive(Clone, Debug)]
pub struct PadDesc {
    /// Side of the square contact face (m).
    pub side: f64,
    /// Plate thickness (m).
    pub thickness: f64,
    /// Density implied by the URDF mass and plate volume (kg/m³).
    pub density: f64,
    /// link7_from_pad: the pad frame sits on the centre of the contact face, z = outward normal.
    pub mount: Pose,
    /// Inertia in the pad frame.
    pub inertia: Inertia,
    /// Centre of the plate (collision box) in the pad frame.
    pub plate_center: Vector3<f64>,
}

impl PadDesc {
    /// The same plate (density, thickness) with a different side: mass and inertia rescaled.
    pub fn with_side(&self, side: f64) -> Result<PadDesc, DescriptionError> {
        if !side.is_finite() || side <= 0.02 || side > 0.60 {
            return Err(DescriptionError::PadSide(side));
        }
        let mut p = self.clone();
        p.side = side;
        p.inertia = plate_inertia(side, self.thickness, self.density, self.plate_center);
        Ok(p)
    }
}

fn plate_inertia(side: f64, thickness: f64, density: f64, center: Vector3<f64>) -> Inertia {
    let m = side * side * thickness * density;
    let ixx = m / 12.0 * (side * side + thickness * thickness);
    let izz = m / 12.0 * (2.0 * side * side);
    Inertia {
        mass: m,
        com: center,
        inertia: Matrix3::from_diagonal(&Vector3::new(ixx, ixx, izz)),
    }
}

/// A whole arm: seven revolute joints base → link7, and the pad on link 7.
#[derive(Clone, Debug)]
pub struct ArmDescription {
    pub joints: Vec<JointDesc>,
    pub pad: PadDesc,
}

impl ArmDescription {
    /// The arm of `assets/kuka_lwr4p.urdf`.
    pub fn default_arm() -> ArmDescription {
        Self::from_urdf_str(DEFAULT_URDF).expect("bundled URDF is valid")
    }

    pub fn from_urdf_str(s: &str) -> Result<ArmDescription, DescriptionError> {
        let robot =
            urdf_rs::read_from_string(s).map_err(|e| DescriptionError::Parse(e.to_string()))?;
        let (joints, last) = revolute_chain(&robot)?;
        let pad = pad_of(&robot, &last)?;
        Ok(ArmDescription { joints, pad })
    }

    /// The same arm with a pad of another side (mass and inertia rescaled).
    pub fn with_pad_side(&self, side: f64) -> Result<ArmDescription, DescriptionError> {
        let mut d = self.clone();
        d.pad = self.pad.with_side(side)?;
        Ok(d)
    }

    /// Link 7 with the pad merged into it (what the controller's model uses), in link-7 axes.
    pub fn link7_with_pad(&self) -> Inertia {
        self.joints[NJ - 1]
            .link
            .combined(&self.pad.inertia.transformed(&self.pad.mount))
    }
}

fn find_link<'r>(
    robot: &'r urdf_rs::Robot,
    name: &str,
) -> Result<&'r urdf_rs::Link, DescriptionError> {
    robot
        .links
        .iter()
        .find(|l| l.name == name)
        .ok_or_else(|| DescriptionError::Structure(format!("missing link `{name}`")))
}

/// A link's inertia in its own frame (the URDF's inertial origin applied).
fn inertia_of(l: &urdf_rs::Link) -> Inertia {
    let o = &l.inertial.origin;
    let i = &l.inertial.inertia;
    let tensor = Matrix3::new(
        i.ixx, i.ixy, i.ixz, i.ixy, i.iyy, i.iyz, i.ixz, i.iyz, i.izz,
    );
    let frame = Pose::from_xyz_rpy(o.xyz.0, o.rpy.0);
    Inertia {
        mass: l.inertial.mass.value,
        com: frame.p,
        inertia: frame.r * tensor * frame.r.transpose(),
    }
}

/// The chain of revolute joints from `base_link` (exactly [`NJ`]), and the name of its last
/// link.
fn revolute_chain(robot: &urdf_rs::Robot) -> Result<(Vec<JointDesc>, String), DescriptionError> {
    let mut joints = Vec::with_capacity(NJ);
    let mut current = "base_link".to_string();
    find_link(robot, &current)?;
    while let Some(j) = robot
        .joints
        .iter()
        .find(|j| j.parent.link == current && j.joint_type == urdf_rs::JointType::Revolute)
    {
        let axis = Vector3::from(j.axis.xyz.0);
        let n = axis.norm();
        if n.is_nan() || n <= 0.0 {
            return Err(DescriptionError::Structure(format!(
                "joint `{}` has a zero axis",
                j.name
            )));
        }
        let child = find_link(robot, &j.child.link)?;
        joints.push(JointDesc {
            name: j.name.clone(),
            origin: Pose::from_xyz_rpy(j.origin.xyz.0, j.origin.rpy.0),
            axis: axis / n,
            lower: j.limit.lower,
            upper: j.limit.upper,
            max_velocity: j.limit.velocity,
            max_torque: j.limit.effort,
            link: inertia_of(child),
        });
        current = j.child.link.clone();
    }
    if joints.len() != NJ {
        return Err(DescriptionError::Structure(format!(
            "expected a chain of {NJ} revolute joints from base_link, found {}",
            joints.len()
        )));
    }
    Ok((joints, current))
}

/// The square pad plate fixed to the last link: its size, density, mount and inertia.
fn pad_of(robot: &urdf_rs::Robot, last: &str) -> Result<PadDesc, DescriptionError> {
    let mount_joint = robot
        .joints
        .iter()
        .find(|j| j.parent.link == last && j.joint_type == urdf_rs::JointType::Fixed)
        .ok_or_else(|| DescriptionError::Structure("no fixed pad joint on the last link".into()))?;
    let pad_link = find_link(robot, &mount_joint.child.link)?;
    let col = pad_link
        .collision
        .first()
        .ok_or_else(|| DescriptionError::Structure("pad link has no collision box".into()))?;
    let urdf_rs::Geometry::Box { size } = &col.geometry else {
        return Err(DescriptionError::Structure(
            "pad collision must be a box".into(),
        ));
    };
    let (sx, sy, th) = (size.0[0], size.0[1], size.0[2]);
    if (sx - sy).abs() > 1e-12 {
        return Err(DescriptionError::Structure("pad must be square".into()));
    }
    let inertia = inertia_of(pad_link);
    let density = inertia.mass / (sx * sy * th);
    Ok(PadDesc {
        side: sx,
        thickness: th,
        density,
        mount: Pose::from_xyz_rpy(mount_joint.origin.xyz.0, mount_joint.origin.rpy.0),
        inertia,
        plate_center: Vector3::from(col.origin.xyz.0),
    })
}
