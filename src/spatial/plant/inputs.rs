//! The inputs of a [`SpatialPlant`] between steps: thrust commands, a body
//! wrench in their place, the joint commands and the current (held over
//! the next step; module docs of [`super`]).

use nalgebra::{Vector3, Vector6};

use super::SpatialPlant;
use crate::error::{check_finite, check_len, Error, Result};
use crate::spatial::hydrodynamics::OceanCurrent;
use crate::spatial::joint_drive::JointDrive;

impl SpatialPlant {
    /// Set the thrust commands (N; clamped to the limits when applied);
    /// refused under a body-wrench input.
    pub fn set_thrust_command(&mut self, command: &[f64]) -> Result<()> {
        if self.body_wrench.is_some() {
            return Err(Error::invalid(
                "thrust",
                "the base is driven by a body wrench; the thrusters are idle",
            ));
        }
        check_len("thrust", self.thrust_command.len(), command.len())?;
        check_finite("thrust", command)?;
        self.thrust_command.copy_from_slice(command);
        if let Some(t) = self.dynamics.thrusters() {
            if t.time_constant() == 0.0 {
                for (f, &c) in self.thrust.iter_mut().zip(command) {
                    *f = t.saturate(c);
                }
            }
        }
        Ok(())
    }

    /// Set the body wrench `tau_b` (N, N m, `{b}`, about the body origin) of
    /// a plant built with [`super::PlantConfig::body_wrench`]; refused otherwise.
    pub fn set_body_wrench(&mut self, wrench: &[f64; 6]) -> Result<()> {
        check_finite("body wrench", wrench)?;
        match &mut self.body_wrench {
            Some(w) => {
                *w = Vector6::from(*wrench);
                Ok(())
            }
            None => Err(Error::invalid(
                "body wrench",
                "the plant's base is driven by its thrusters",
            )),
        }
    }

    /// The body wrench input, if the base is driven by one.
    pub fn body_wrench(&self) -> Option<&Vector6<f64>> {
        self.body_wrench.as_ref()
    }

    /// Replace the ocean current by the constant `v_c` (m/s, `{n}`) from the
    /// next step on; no effect in vacuum.
    pub fn set_current(&mut self, v_c: &[f64; 3]) -> Result<()> {
        let c = OceanCurrent::constant(Vector3::from(*v_c))?;
        self.dynamics.set_current(c);
        Ok(())
    }

    /// Set the joint commands of a torque or velocity drive (efforts or
    /// velocities, one per joint); refused under a replay.
    pub fn set_joint_command(&mut self, command: &[f64]) -> Result<()> {
        check_len("joint command", self.dynamics.n_joints(), command.len())?;
        check_finite("joint command", command)?;
        match &mut self.inputs.drive {
            JointDrive::Torque(c) | JointDrive::VelocityIdeal(c) => c.copy_from_slice(command),
            JointDrive::VelocityPd { command: c, .. } => c.copy_from_slice(command),
            JointDrive::Replay(_) => {
                return Err(Error::invalid(
                    "joint command",
                    "the joints follow the replayed trajectory",
                ))
            }
        }
        Ok(())
    }
}
