//! The instance's life cycle (FMI 2.0 Sec. 4.2.4, Fig. 9): the experiment's
//! times, initialization mode (where the running model is built from the
//! values and the outputs are computed), `fmi2Terminate` and `fmi2Reset`.

use crate::fmi::types::Status;

use super::Instance;
use crate::fmi::logging::Category;
use crate::fmi::model::Model;
use crate::fmi::state::{self, MachineState};

impl Instance {
    /// `fmi2SetupExperiment`.
    pub fn setup_experiment(&mut self, start: f64, stop: Option<f64>) -> Status {
        if !self.allowed("fmi2SetupExperiment", state::SETUP_EXPERIMENT) {
            return Status::Error;
        }
        self.log_call(|| format!("fmi2SetupExperiment(startTime={start}, stopTime={stop:?})"));
        if !start.is_finite() {
            return self.error(&format!(
                "fmi2SetupExperiment: startTime must be finite, got {start:e}"
            ));
        }
        if let Some(s) = stop {
            if !s.is_finite() || s < start {
                return self.error(&format!(
                    "fmi2SetupExperiment: stopTime = {s:e} must be finite and >= startTime = {start:e}"
                ));
            }
        }
        self.start_time = start;
        self.stop_time = stop;
        Status::Ok
    }

    /// `fmi2EnterInitializationMode`.
    pub fn enter_initialization_mode(&mut self) -> Status {
        if !self.allowed(
            "fmi2EnterInitializationMode",
            state::ENTER_INITIALIZATION_MODE,
        ) {
            return Status::Error;
        }
        self.log_call(|| "fmi2EnterInitializationMode()".into());
        self.state = MachineState::InitializationMode;
        self.model = None;
        self.outputs_fresh = false;
        Status::Ok
    }

    /// The running model for the current values, checked by the model.
    fn build_model(&self) -> Result<Box<dyn Model>, String> {
        self.def.validate(&self.values)?;
        self.def.initialize(&self.values).map_err(|e| e.to_string())
    }

    /// Build the model from the values if there is none, and compute the
    /// outputs if they are stale; every output must be finite (else the
    /// previous outputs are kept and the error returned).
    pub(super) fn refresh(&mut self, function: &str) -> Status {
        if self.outputs_fresh {
            return Status::Ok;
        }
        if self.model.is_none() {
            match self.build_model() {
                Ok(m) => self.model = Some(m),
                Err(e) => {
                    return self.error(&format!(
                        "{function}: the parameters are not consistent: {e}"
                    ))
                }
            }
        }
        for &r in &self.outputs {
            self.rollback.set(r, self.values.get(r));
        }
        let m = self.model.as_mut().expect("built above");
        let written = m.write_outputs(&mut self.values);
        let bad = self
            .outputs
            .iter()
            .copied()
            .find(|&r| !self.values.get(r).is_finite());
        if written.is_err() || bad.is_some() {
            let t = self.time();
            let what = match (written, bad) {
                (Err(e), _) => e.to_string(),
                (Ok(()), Some(r)) => format!(
                    "output `{}` = {:e} is not finite",
                    self.def.variables().variables()[r as usize].name,
                    self.values.get(r)
                ),
                (Ok(()), None) => unreachable!("one of them failed"),
            };
            for &r in &self.outputs {
                self.values.set(r, self.rollback.get(r));
            }
            return self.error(&format!(
                "{function}: evaluating the outputs at t = {t} failed: {what}"
            ));
        }
        self.outputs_fresh = true;
        Status::Ok
    }

    /// `fmi2ExitInitializationMode`: build the model; on an inconsistent set
    /// of parameters stay in initialization mode.
    pub fn exit_initialization_mode(&mut self) -> Status {
        if !self.allowed(
            "fmi2ExitInitializationMode",
            state::EXIT_INITIALIZATION_MODE,
        ) {
            return Status::Error;
        }
        self.log_call(|| "fmi2ExitInitializationMode()".into());
        let s = self.refresh("fmi2ExitInitializationMode");
        if s != Status::Ok {
            return s;
        }
        self.state = MachineState::StepComplete;
        if self.events_on() {
            let msg = self
                .model
                .as_ref()
                .expect("refreshed")
                .initialized_message();
            self.log(Status::Ok, Category::Events, &msg);
        }
        Status::Ok
    }

    /// `fmi2Terminate`.
    pub fn terminate(&mut self) -> Status {
        if !self.allowed("fmi2Terminate", state::TERMINATE) {
            return Status::Error;
        }
        self.log_call(|| "fmi2Terminate()".into());
        self.state = MachineState::Terminated;
        Status::Ok
    }

    /// `fmi2Reset`: back to the state after `fmi2Instantiate`, start values
    /// restored (the logging settings and the FMU states are kept).
    pub fn reset(&mut self) -> Status {
        if !self.allowed("fmi2Reset", state::RESET) {
            return Status::Error;
        }
        self.log_call(|| "fmi2Reset()".into());
        self.state = MachineState::Instantiated;
        let start = self.def.variables().start_values();
        self.values.as_mut_slice().copy_from_slice(start.as_slice());
        self.model = None;
        self.outputs_fresh = false;
        self.start_time = 0.0;
        self.stop_time = None;
        Status::Ok
    }
}
