//! The byte form of a [`SpatialPlant`]'s state (a snapshot), for saved
//! simulator states (the FMU's `fmi2GetFMUstate` / serialisation).
//!
//! # Layout
//! Little-endian `f64`s, in this order (`l` joints, `n` thrusters of the
//! parameter file, `c` = `l` for a torque or velocity drive and 0 for a
//! replay, `w` = 6 under a body-wrench input and 0 otherwise):
//!
//! | field | count |
//! |---|---|
//! | time `t` (s) | 1 |
//! | position `p` (m, `{n}`) | 3 |
//! | attitude quaternion `w, x, y, z` (body to `{n}`) | 4 |
//! | joint positions `q` | `l` |
//! | velocities `v = [nu; q']` | `6 + l` |
//! | thrusts acting `f` (N) | `n` |
//! | thrust commands (N) | `n` |
//! | PD servo reference `q_ref` | `l` |
//! | joint commands of the drive | `c` |
//! | body wrench `tau_b` | `w` |
//! | `W_fluid`, `W_act` (J) | 2 |
//!
//! The snapshot holds everything that, with the plant's configuration,
//! determines the continuation bit for bit; the configuration (model,
//! parameters, drive kind, `dt`, the current) is not in it.
//!
//! # Checks on restoring
//! A snapshot is host input: its length must be the plant's
//! [`SpatialPlant::snapshot_len`], every value finite, and the state one the
//! plant can reach: a unit quaternion (to [`QUATERNION_TOLERANCE`]; the plant
//! normalises it at every step), thrusts within the limits
//! `[-reverse, forward]` (they are clamped commands or a lag towards one),
//! joint rates of an ideal servo within the URDF velocity limits (they are
//! clamped commands). On an error nothing changes.

use nalgebra::{Quaternion, UnitQuaternion, Vector3, Vector6};

use super::SpatialPlant;
use crate::error::{Error, Result};
use crate::spatial::joint_drive::JointDrive;
use crate::spatial::pose::VehiclePose;

/// Largest `| |e| - 1 |` of a restored attitude quaternion.
pub const QUATERNION_TOLERANCE: f64 = 1e-9;

fn refuse(reason: impl Into<String>) -> Error {
    Error::invalid("plant snapshot", reason)
}

/// Reads the snapshot's fields in order (module docs).
struct Reader<'a> {
    bytes: &'a [u8],
    at: usize,
}

impl Reader<'_> {
    fn fill(&mut self, what: &str, out: &mut [f64]) -> Result<()> {
        for x in out.iter_mut() {
            let b: [u8; 8] = self
                .bytes
                .get(self.at..self.at + 8)
                .and_then(|s| s.try_into().ok())
                .ok_or_else(|| refuse("truncated"))?;
            self.at += 8;
            *x = f64::from_le_bytes(b);
            if !x.is_finite() {
                return Err(refuse(format!("{what} = {x} is not finite")));
            }
        }
        Ok(())
    }

    fn vec(&mut self, what: &str, n: usize) -> Result<Vec<f64>> {
        let mut v = vec![0.0; n];
        self.fill(what, &mut v)?;
        Ok(v)
    }
}

impl SpatialPlant {
    fn joint_command(&self) -> Option<&[f64]> {
        match &self.inputs.drive {
            JointDrive::Torque(c) | JointDrive::VelocityIdeal(c) => Some(c),
            JointDrive::VelocityPd { command, .. } => Some(command),
            JointDrive::Replay(_) => None,
        }
    }

    /// Bytes of [`SpatialPlant::save_snapshot`] (module docs).
    pub fn snapshot_len(&self) -> usize {
        let l = self.q.len();
        let n = self.thrust.len();
        let c = self.joint_command().map_or(0, <[f64]>::len);
        let w = if self.body_wrench.is_some() { 6 } else { 0 };
        8 * (1 + 3 + 4 + l + self.v.len() + 2 * n + l + c + w + 2)
    }

    /// Append the state's snapshot (module docs) to `out`.
    pub fn save_snapshot(&self, out: &mut Vec<u8>) {
        let e = self.pose.orientation.quaternion();
        let head = [
            self.time,
            self.pose.position.x,
            self.pose.position.y,
            self.pose.position.z,
            e.w,
            e.i,
            e.j,
            e.k,
        ];
        let wrench = self.body_wrench.as_ref().map_or(&[][..], |w| w.as_slice());
        let fields: [&[f64]; 9] = [
            &head,
            &self.q,
            &self.v,
            &self.thrust,
            &self.thrust_command,
            &self.inputs.q_ref,
            self.joint_command().unwrap_or(&[]),
            wrench,
            &self.work,
        ];
        for x in fields.iter().flat_map(|f| f.iter()) {
            out.extend_from_slice(&x.to_le_bytes());
        }
    }

    /// Continue from a snapshot of a plant of the same configuration
    /// (module docs: the checks). On an error the state is unchanged.
    pub fn restore_snapshot(&mut self, bytes: &[u8]) -> Result<()> {
        if bytes.len() != self.snapshot_len() {
            return Err(refuse(format!(
                "{} bytes, this plant's snapshot has {}",
                bytes.len(),
                self.snapshot_len()
            )));
        }
        let (l, n) = (self.q.len(), self.thrust.len());
        let mut r = Reader { bytes, at: 0 };
        let mut head = [0.0; 8];
        r.fill("time or pose", &mut head)?;
        let q = r.vec("q", l)?;
        let v = r.vec("v", self.v.len())?;
        let thrust = r.vec("thrust", n)?;
        let thrust_command = r.vec("thrust command", n)?;
        let q_ref = r.vec("servo reference", l)?;
        let command = r.vec(
            "joint command",
            self.joint_command().map_or(0, <[f64]>::len),
        )?;
        let wrench = r.vec(
            "body wrench",
            if self.body_wrench.is_some() { 6 } else { 0 },
        )?;
        let mut work = [0.0; 2];
        r.fill("work", &mut work)?;
        let e = Quaternion::new(head[4], head[5], head[6], head[7]);
        if (e.norm() - 1.0).abs() > QUATERNION_TOLERANCE {
            return Err(refuse(format!(
                "the attitude quaternion has norm {}, not 1",
                e.norm()
            )));
        }
        if let Some(t) = self.dynamics.thrusters() {
            let lim = t.limits();
            if let Some(k) = thrust
                .iter()
                .position(|&f| f > lim.forward || f < -lim.reverse)
            {
                return Err(refuse(format!(
                    "thrust {} = {} N is outside [-{}, {}] N",
                    k + 1,
                    thrust[k],
                    lim.reverse,
                    lim.forward
                )));
            }
        }
        if self.body_wrench.is_some() && thrust.iter().any(|&f| f != 0.0) {
            return Err(refuse(
                "thrust under a body-wrench input, where the thrusters are idle",
            ));
        }
        if let JointDrive::VelocityIdeal(_) = &self.inputs.drive {
            for (i, lim) in self.inputs.limits.iter().enumerate() {
                let w = v[6 + i];
                if lim.velocity.is_finite() && lim.velocity > 0.0 && w.abs() > lim.velocity {
                    return Err(refuse(format!(
                        "joint {} moves at {w}, beyond its velocity limit {}",
                        i + 1,
                        lim.velocity
                    )));
                }
            }
        }
        self.time = head[0];
        self.pose = VehiclePose::new(
            Vector3::new(head[1], head[2], head[3]),
            UnitQuaternion::new_unchecked(e),
        );
        self.q.copy_from_slice(&q);
        self.v.copy_from_slice(&v);
        self.thrust.copy_from_slice(&thrust);
        self.thrust_command.copy_from_slice(&thrust_command);
        self.inputs.q_ref.copy_from_slice(&q_ref);
        match &mut self.inputs.drive {
            JointDrive::Torque(c) | JointDrive::VelocityIdeal(c) => c.copy_from_slice(&command),
            JointDrive::VelocityPd { command: c, .. } => c.copy_from_slice(&command),
            JointDrive::Replay(_) => {}
        }
        if let Some(w) = &mut self.body_wrench {
            *w = Vector6::from_column_slice(&wrench);
        }
        self.work = work;
        Ok(())
    }
}
