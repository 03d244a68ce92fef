//! The trace recorder: one trace row per control step (the sensed state, the command, the
//! controller's task quantities and its QP report). Column names: see [`crate::trace`].

use super::drive::{Flow, Observer};
use super::tracker::ImpactMapEvent;
use crate::control::{Controller, StepOutput};
use crate::interface::{SensorReading, TorqueCommand};
use crate::model::{ARM_NAMES, NJ};
use crate::trace::{ColumnData, Trace};
use nalgebra::{Matrix3, Vector3};

/// Records every step into a [`Trace`].
#[derive(Clone)]
pub struct TraceRecorder {
    pub trace: Trace,
}

impl TraceRecorder {
    pub fn with_capacity(rows: usize) -> Self {
        TraceRecorder {
            trace: Trace::with_capacity(rows),
        }
    }
}

impl Observer for TraceRecorder {
    fn after(&mut self, s: &SensorReading, out: &StepOutput, ctrl: &Controller) -> Flow {
        let tr = &mut self.trace;
        tr.begin_row();
        tr.put_f64(|| "t".into(), s.t);
        tr.put_str(|| "mode".into(), out.mode.as_str());
        joints(tr, s, &out.command);
        pads(tr, ctrl);
        box_state(tr, s, ctrl);
        contacts(tr, s, ctrl);
        pad_references(tr, ctrl);
        qp(tr, out);
        feedback(tr, ctrl);
        tr.end_row();
        Flow::Continue
    }
}

/// `{arm}_q_{j}`, `{arm}_dq_{j}`, `{arm}_tau_{j}`.
fn joints(tr: &mut Trace, s: &SensorReading, cmd: &TorqueCommand) {
    for (a, arm) in ARM_NAMES.iter().enumerate() {
        for j in 0..NJ {
            tr.put_f64(|| format!("{arm}_q_{j}"), s.q[a][j]);
        }
        for j in 0..NJ {
            tr.put_f64(|| format!("{arm}_dq_{j}"), s.dq[a][j]);
        }
        for j in 0..NJ {
            tr.put_f64(|| format!("{arm}_tau_{j}"), cmd.tau[a][j]);
        }
    }
}

/// The pads' pose, twist and link-4 direction at the measured state.
fn pads(tr: &mut Trace, ctrl: &Controller) {
    for (a, arm) in ARM_NAMES.iter().enumerate() {
        let t = &ctrl.telemetry()[a];
        tr.put_vec3(|| format!("{arm}_pos"), &t.pos);
        tr.put_vec3(|| format!("{arm}_vel"), &t.vel);
        tr.put_mat3(|| format!("{arm}_rot"), &t.rot);
        tr.put_vec3(|| format!("{arm}_angvel"), &t.angvel);
        tr.put_vec3(|| format!("{arm}_dir"), &t.dir);
        tr.put_vec3(|| format!("{arm}_dirvel"), &t.dirvel);
    }
}

/// The box state, its post-impact reference and task errors (NaN outside the post mode),
/// the active position-task error and the QP's planned box acceleration.
fn box_state(tr: &mut Trace, s: &SensorReading, ctrl: &Controller) {
    tr.put_vec3(|| "box_pos".into(), &s.box_pose.p);
    tr.put_vec3(|| "box_vel".into(), &s.box_linvel);
    tr.put_mat3(|| "box_rot".into(), &s.box_pose.r);
    tr.put_vec3(|| "box_angvel".into(), &s.box_angvel);
    let bt = ctrl.box_telemetry();
    let nan3 = Vector3::from_element(f64::NAN);
    let (rp, rv, rr, rw) = match (bt.active, bt.ref_pos, bt.ref_ori) {
        (true, Some(p), Some(o)) => (p.pos, p.vel, o.rot, o.angvel),
        _ => (nan3, nan3, Matrix3::from_element(f64::NAN), nan3),
    };
    tr.put_vec3(|| "ref_box_pos".into(), &rp);
    tr.put_vec3(|| "ref_box_vel".into(), &rv);
    tr.put_mat3(|| "ref_box_rot".into(), &rr);
    tr.put_vec3(|| "ref_box_angvel".into(), &rw);
    let if_active = |x: f64| if bt.active { x } else { f64::NAN };
    tr.put_f64(|| "box_pos_err".into(), if_active(bt.pos_err));
    tr.put_f64(|| "box_ori_err".into(), if_active(bt.ori_err));
    // the active position task's error: pads (norm over both arms) before the post-impact
    // mode, the box after
    let tm = ctrl.telemetry();
    let active = if bt.active {
        bt.pos_err
    } else {
        tm[0].pos_err.hypot(tm[1].pos_err)
    };
    tr.put_f64(|| "task_pos_err".into(), active);
    for (k, name) in ["x", "y", "z"].iter().enumerate() {
        tr.put_f64(|| format!("qp_box_acc_{name}"), if_active(bt.qp_box_acc[k]));
        tr.put_f64(
            || format!("qp_box_angacc_{name}"),
            if_active(bt.qp_box_acc[3 + k]),
        );
    }
}

/// Measured contact forces and points per pad, and the QP's planned normal force.
fn contacts(tr: &mut Trace, s: &SensorReading, ctrl: &Controller) {
    let bt = ctrl.box_telemetry();
    for (a, arm) in ARM_NAMES.iter().enumerate() {
        let c = &s.pads[a];
        tr.put_f64(|| format!("{arm}_contact_normal_force"), c.normal_force);
        tr.put_f64(
            || format!("{arm}_contact_tangential_force"),
            c.tangential_force,
        );
        tr.put_u32(|| format!("{arm}_contact_points"), c.n_points as u32);
        tr.put_f64(
            || format!("{arm}_qp_normal_force"),
            if bt.active {
                bt.qp_normal_force[a]
            } else {
                f64::NAN
            },
        );
        let target = ctrl.settings().post.squeeze;
        tr.put_f64(
            || format!("{arm}_force_target"),
            if bt.active { target } else { f64::NAN },
        );
    }
}

/// The pads' active references and their task errors.
fn pad_references(tr: &mut Trace, ctrl: &Controller) {
    let tm = ctrl.telemetry();
    for (a, arm) in ARM_NAMES.iter().enumerate() {
        let t = &tm[a];
        tr.put_vec3(|| format!("ref_{arm}_pos"), &t.ref_pos.pos);
        tr.put_vec3(|| format!("ref_{arm}_vel"), &t.ref_pos.vel);
        tr.put_vec3(|| format!("ref_{arm}_acc"), &t.ref_pos.acc);
        tr.put_mat3(|| format!("ref_{arm}_rot"), &t.ref_ori.rot);
        tr.put_vec3(|| format!("ref_{arm}_angvel"), &t.ref_ori.angvel);
        tr.put_vec3(|| format!("ref_{arm}_angacc"), &t.ref_ori.angacc);
        tr.put_vec3(|| format!("ref_{arm}_dir"), &t.ref_dir.dir);
        tr.put_vec3(|| format!("ref_{arm}_dirvel"), &t.ref_dir.dirvel);
        tr.put_vec3(|| format!("ref_{arm}_diracc"), &t.ref_dir.diracc);
    }
    for (a, arm) in ARM_NAMES.iter().enumerate() {
        tr.put_f64(|| format!("{arm}_pos_err"), tm[a].pos_err);
        tr.put_f64(|| format!("{arm}_ori_err"), tm[a].ori_err);
        tr.put_f64(|| format!("{arm}_dir_err"), tm[a].dir_err);
    }
}

/// The QP report of the step.
fn qp(tr: &mut Trace, out: &StepOutput) {
    let rep = out.qp;
    tr.put_str(|| "qp_status".into(), rep.status.as_str());
    tr.put_u32(|| "qp_iterations".into(), rep.iterations);
    tr.put_f64(|| "qp_solve_us".into(), rep.solve_us);
}

/// The impact maps of the run's impact events (`impact_map_*`, one row per control step, NaN
/// except at the step where an event's map is compared with the simulation), appended after
/// the run: `impact_map_event` (the event's number from 1, 0 elsewhere),
/// `impact_map_t_start`, `impact_map_energy_err` and the map's generalised velocity
/// (`impact_map_{arm}_dq_{j}`, `impact_map_box_vel_{c}`, `impact_map_box_angvel_{c}`).
pub fn impact_map_columns(tr: &mut Trace, events: &[ImpactMapEvent]) -> anyhow::Result<()> {
    let n = tr.n_rows();
    let mut number = vec![0u32; n];
    let mut t_start = vec![f64::NAN; n];
    let mut err = vec![f64::NAN; n];
    let mut nu = vec![vec![f64::NAN; n]; crate::model::impact::NV];
    for (k, e) in events.iter().enumerate().filter(|(_, e)| e.step < n) {
        number[e.step] = k as u32 + 1;
        t_start[e.step] = e.t_start;
        err[e.step] = e.energy_err;
        for (i, v) in nu.iter_mut().enumerate() {
            v[e.step] = e.predicted[i];
        }
    }
    tr.push_column("impact_map_event", ColumnData::U32(number))?;
    tr.push_column("impact_map_t_start", ColumnData::F64(t_start))?;
    tr.push_column("impact_map_energy_err", ColumnData::F64(err))?;
    let mut nu = nu.into_iter();
    for arm in ARM_NAMES {
        for j in 0..NJ {
            let v = nu.next().expect("ν has 20 entries");
            tr.push_column(&format!("impact_map_{arm}_dq_{j}"), ColumnData::F64(v))?;
        }
    }
    for q in ["vel", "angvel"] {
        for c in ["x", "y", "z"] {
            let v = nu.next().expect("ν has 20 entries");
            tr.push_column(&format!("impact_map_box_{q}_{c}"), ColumnData::F64(v))?;
        }
    }
    Ok(())
}

/// The errors the position tasks fed back (max over the tasks) and the measured state against
/// both extended references (see `FeedbackTelemetry`).
fn feedback(tr: &mut Trace, ctrl: &Controller) {
    let f = ctrl.feedback_telemetry();
    tr.put_f64(|| "feedback_pos_err".into(), f.pos_err());
    tr.put_f64(|| "feedback_vel_err".into(), f.vel_err());
    tr.put_f64(|| "feedback_accel".into(), f.accel());
    tr.put_f64(|| "vel_err_vs_ante_ref".into(), f.vel_err_vs_ante_ref);
    tr.put_f64(|| "vel_err_vs_post_ref".into(), f.vel_err_vs_post_ref);
}
