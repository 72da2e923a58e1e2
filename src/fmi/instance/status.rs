//! The status queries `fmi2Get*Status` (FMI 2.0 Sec. 4.2.3): steps are
//! synchronous, so only the last successful time and `fmi2Terminated` have
//! values.

// The status kinds keep the standard's names in match patterns.
#![allow(non_upper_case_globals)]

use crate::fmi::types::*;

use super::Instance;
use crate::fmi::state;

impl Instance {
    /// `fmi2GetStatus`: `fmi2DoStepStatus` and `fmi2PendingStatus` only exist
    /// for asynchronous steps, which this FMU does not make.
    pub fn get_status(&mut self, kind: fmi2StatusKind) -> Status {
        if !self.allowed("fmi2GetStatus", state::GET_STATUS) {
            return Status::Error;
        }
        match kind {
            fmi2DoStepStatus | fmi2PendingStatus => self.discard(
                "fmi2GetStatus: no asynchronous step is pending (fmi2DoStep is synchronous)",
            ),
            _ => self.error(&format!(
                "fmi2GetStatus: status kind {kind} is not fmi2DoStepStatus or fmi2PendingStatus"
            )),
        }
    }

    /// `fmi2GetRealStatus`: `fmi2LastSuccessfulTime`.
    pub fn get_real_status(&mut self, kind: fmi2StatusKind, out: &mut f64) -> Status {
        if !self.allowed("fmi2GetRealStatus", state::GET_STATUS) {
            return Status::Error;
        }
        match kind {
            fmi2LastSuccessfulTime => {
                *out = self.time();
                Status::Ok
            }
            _ => self.discard(&format!(
                "fmi2GetRealStatus: status kind {kind} has no Real value (only fmi2LastSuccessfulTime)"
            )),
        }
    }

    /// `fmi2GetIntegerStatus`: no Integer status exists.
    pub fn get_integer_status(&mut self, kind: fmi2StatusKind) -> Status {
        if !self.allowed("fmi2GetIntegerStatus", state::GET_STATUS) {
            return Status::Error;
        }
        self.discard(&format!(
            "fmi2GetIntegerStatus: status kind {kind} has no Integer value"
        ))
    }

    /// `fmi2GetBooleanStatus`: `fmi2Terminated` is always false (the FMU never
    /// asks to end the simulation).
    pub fn get_boolean_status(&mut self, kind: fmi2StatusKind, out: &mut i32) -> Status {
        if !self.allowed("fmi2GetBooleanStatus", state::GET_STATUS) {
            return Status::Error;
        }
        match kind {
            fmi2Terminated => {
                *out = fmi2False;
                Status::Ok
            }
            _ => self.discard(&format!(
                "fmi2GetBooleanStatus: status kind {kind} has no Boolean value (only fmi2Terminated)"
            )),
        }
    }

    /// `fmi2GetStringStatus`: `fmi2PendingStatus` only exists for asynchronous
    /// steps.
    pub fn get_string_status(&mut self, kind: fmi2StatusKind) -> Status {
        if !self.allowed("fmi2GetStringStatus", state::GET_STATUS) {
            return Status::Error;
        }
        self.discard(&format!(
            "fmi2GetStringStatus: status kind {kind} has no String value (no asynchronous step)"
        ))
    }
}
