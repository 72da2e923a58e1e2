//! Stepping (FMI 2.0 Sec. 4.2.2): `fmi2DoStep`, checked against the
//! instance's time and stop time and the model's bounds, with the model's
//! events logged; `fmi2CancelStep` and the derivative functions this FMU
//! does not support.

use crate::fmi::types::Status;

use super::{time_tolerance, Instance};
use crate::fmi::logging::Category;
use crate::fmi::state::{self, MachineState};
use crate::fmi::variables::Num;

impl Instance {
    /// `fmi2DoStep`.
    pub fn do_step(&mut self, tc: f64, h: f64) -> Status {
        if !self.allowed("fmi2DoStep", state::DO_STEP) {
            return Status::Error;
        }
        self.log_call(|| {
            format!("fmi2DoStep(currentCommunicationPoint={tc}, communicationStepSize={h})")
        });
        let t = self.time();
        let (tc_, h_) = (Num(tc), Num(h));
        if !(tc.is_finite() && (tc - t).abs() <= time_tolerance(t)) {
            return self.error(&format!(
                "fmi2DoStep: currentCommunicationPoint = {tc_} is not the FMU's time {t}"
            ));
        }
        if !(h.is_finite() && h > 0.0 && (tc + h).is_finite()) {
            return self.error(&format!(
                "fmi2DoStep: communicationStepSize must be finite and > 0, got {h_}"
            ));
        }
        if let Some(stop) = self.stop_time {
            if tc + h > stop + time_tolerance(stop) {
                return self.error(&format!(
                    "fmi2DoStep: the step to {} goes past the stop time {stop}",
                    Num(tc + h)
                ));
            }
        }
        // Build the model if parameters were set. The outputs at the step's
        // start are needed only for the events (before the step): otherwise
        // inputs set since the last step would have them recomputed for
        // nothing.
        let events = self.events_on();
        if (self.model.is_none() || events) && self.refresh("fmi2DoStep") != Status::Ok {
            return Status::Error;
        }
        let target = tc + h - self.start_time;
        let m = self.model.as_mut().expect("a model in StepComplete");
        if let Err(why) = m.check_step(target) {
            return self.error(&format!(
                "fmi2DoStep: the step from {tc_} by {h_} s is refused: {why}"
            ));
        }
        if events {
            self.before
                .as_mut_slice()
                .copy_from_slice(self.values.as_slice());
        }
        let m = self.model.as_mut().expect("a model in StepComplete");
        if let Err(e) = m.do_step(&self.values, target) {
            self.state = MachineState::Error;
            self.outputs_fresh = false;
            return self.error(&format!(
                "fmi2DoStep: the model failed at t = {}: {e}; the instance is now in the Error state (fmi2SetFMUstate, fmi2Reset or fmi2FreeInstance)",
                self.time()
            ));
        }
        self.outputs_fresh = false;
        if self.refresh("fmi2DoStep") != Status::Ok {
            self.state = MachineState::Error;
            return self.error(
                "fmi2DoStep: the instance is now in the Error state (fmi2SetFMUstate, fmi2Reset or fmi2FreeInstance)",
            );
        }
        if events {
            let m = self.model.as_ref().expect("stepped");
            let t = self.time();
            m.events(&self.before, &self.values, t, &mut |msg| {
                self.log(Status::Ok, Category::Events, msg)
            });
        }
        Status::Ok
    }

    /// `fmi2CancelStep`: only legal while an asynchronous step runs, which
    /// never happens here.
    pub fn cancel_step(&mut self) -> Status {
        if !self.allowed("fmi2CancelStep", state::CANCEL_STEP) {
            return Status::Error;
        }
        Status::Ok
    }

    /// `fmi2SetRealInputDerivatives`: not supported.
    pub fn set_real_input_derivatives(&mut self) -> Status {
        if !self.allowed(
            "fmi2SetRealInputDerivatives",
            state::SET_REAL_INPUT_DERIVATIVES,
        ) {
            return Status::Error;
        }
        self.error("fmi2SetRealInputDerivatives: not supported (canInterpolateInputs = false)")
    }

    /// `fmi2GetRealOutputDerivatives`: not supported.
    pub fn get_real_output_derivatives(&mut self) -> Status {
        if !self.allowed(
            "fmi2GetRealOutputDerivatives",
            state::GET_REAL_OUTPUT_DERIVATIVES,
        ) {
            return Status::Error;
        }
        self.error("fmi2GetRealOutputDerivatives: not supported (maxOutputDerivativeOrder = 0)")
    }

    /// `fmi2GetDirectionalDerivative`: not supported.
    pub fn get_directional_derivative(&mut self) -> Status {
        if !self.allowed(
            "fmi2GetDirectionalDerivative",
            state::GET_DIRECTIONAL_DERIVATIVE,
        ) {
            return Status::Error;
        }
        self.error(
            "fmi2GetDirectionalDerivative: not supported (providesDirectionalDerivative = false)",
        )
    }
}
