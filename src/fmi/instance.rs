//! One FMU instance: the state machine, the value store, logging, and the
//! model. Every FMI function is a method here returning a [`Status`]; the
//! exported C functions ([`super::functions`]) only convert pointers.
//!
//! # Errors
//! Every error is logged through the host's logger (category
//! `logStatusError`, always on). Two kinds:
//! - a refused request (a call in the wrong state, an unknown value reference,
//!   a value that is NaN or out of range, a parameter that cannot be set now,
//!   an inconsistent set of parameters at `fmi2ExitInitializationMode`, a
//!   foreign serialized state): `fmi2Error`, and nothing changes: the instance
//!   stays in its state and can be used further;
//! - a model failure during a step (a non-finite rate): `fmi2Error`, and the
//!   instance enters the Error state, from which `fmi2SetFMUstate`,
//!   `fmi2Reset` and `fmi2FreeInstance` lead out.

// The status kinds keep the standard's names in match patterns.
#![allow(non_upper_case_globals)]

use std::ffi::{CStr, CString};
use std::os::raw::c_void;

use crate::fmi::types::*;

use super::model::FmuModel;
use super::serialize::Snapshot;
use super::state::{self, mask_names, MachineState};
use super::variables::{table, vr, Causality, Values, VarType, LOG_CATEGORIES};

/// A log category (the index into [`LOG_CATEGORIES`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Category {
    /// `logEvents`.
    Events = 0,
    /// `logStatusWarning`.
    Warning = 1,
    /// `logStatusDiscard`.
    Discard = 2,
    /// `logStatusError`.
    Error = 3,
    /// `logCalls`.
    Calls = 4,
}

impl Category {
    fn c_name(self) -> &'static CStr {
        match self {
            Category::Events => c"logEvents",
            Category::Warning => c"logStatusWarning",
            Category::Discard => c"logStatusDiscard",
            Category::Error => c"logStatusError",
            Category::Calls => c"logCalls",
        }
    }

    /// The declared name.
    pub fn name(self) -> &'static str {
        LOG_CATEGORIES[self as usize].0
    }
}

/// One logged message (what a [`Logger::Capture`] keeps).
#[derive(Debug, Clone, PartialEq)]
pub struct LogRecord {
    /// Status passed with the message.
    pub status: Status,
    /// Category name.
    pub category: &'static str,
    /// The message.
    pub message: String,
}

/// Where log messages go.
#[derive(Debug)]
pub enum Logger {
    /// The host's `fmi2CallbackLogger`.
    Host {
        /// The callback.
        logger: unsafe extern "C" fn(
            fmi2ComponentEnvironment,
            fmi2String,
            fmi2Status,
            fmi2String,
            fmi2String,
            ...
        ),
        /// The host's environment pointer.
        env: *mut c_void,
    },
    /// Kept in memory (Rust tests).
    Capture(std::cell::RefCell<Vec<LogRecord>>),
}

impl Logger {
    fn emit(&self, instance: &CStr, status: Status, cat: Category, msg: &str) {
        match self {
            Logger::Host { logger, env } => {
                let text = CString::new(msg.replace('\0', " ")).unwrap_or_default();
                // SAFETY: the host's logger, called with a fixed "%s" format and
                // one NUL-terminated string argument.
                unsafe {
                    logger(
                        *env,
                        instance.as_ptr(),
                        status.raw(),
                        cat.c_name().as_ptr(),
                        c"%s".as_ptr(),
                        text.as_ptr(),
                    );
                }
            }
            Logger::Capture(v) => v.borrow_mut().push(LogRecord {
                status,
                category: cat.name(),
                message: msg.to_string(),
            }),
        }
    }
}

/// One FMU instance.
#[derive(Debug)]
pub struct Instance {
    name: CString,
    logger: Logger,
    enabled: [bool; LOG_CATEGORIES.len()],
    state: MachineState,
    values: Values,
    /// The values before an `fmi2Set*` that retunes parameters while stepping
    /// (restored if the retuned model is refused); kept so that no set
    /// allocates.
    rollback: Values,
    model: Option<FmuModel>,
    outputs_fresh: bool,
    start_time: f64,
    stop_time: Option<f64>,
}

fn time_tolerance(t: f64) -> f64 {
    1e-9 * (1.0 + t.abs())
}

impl Instance {
    /// A new instance named `name` (not empty), logging to `logger`, with all
    /// categories on when `logging_on`.
    pub fn new(name: &str, logger: Logger, logging_on: bool) -> Instance {
        Instance {
            name: CString::new(name.replace('\0', " ")).unwrap_or_default(),
            logger,
            enabled: [logging_on; LOG_CATEGORIES.len()],
            state: MachineState::Instantiated,
            values: table().start_values(),
            rollback: table().start_values(),
            model: None,
            outputs_fresh: false,
            start_time: 0.0,
            stop_time: None,
        }
    }

    /// The machine state.
    pub fn state(&self) -> MachineState {
        self.state
    }

    /// The captured log (empty for a host logger).
    pub fn captured(&self) -> Vec<LogRecord> {
        match &self.logger {
            Logger::Capture(v) => v.borrow().clone(),
            Logger::Host { .. } => Vec::new(),
        }
    }

    /// The value store.
    pub fn values(&self) -> &Values {
        &self.values
    }

    /// Log `msg` with `status` in `category` (errors always, the rest when the
    /// category is enabled).
    pub fn log(&self, status: Status, category: Category, msg: &str) {
        if status >= Status::Error || self.enabled[category as usize] {
            self.logger.emit(&self.name, status, category, msg);
        }
    }

    /// Log an error and return `fmi2Error`.
    pub fn error(&self, msg: &str) -> Status {
        self.log(Status::Error, Category::Error, msg);
        Status::Error
    }

    fn discard(&self, msg: &str) -> Status {
        self.log(Status::Discard, Category::Discard, msg);
        Status::Discard
    }

    /// Log a call (when `logCalls` is on; `msg` is only built then).
    pub fn log_call(&self, msg: impl FnOnce() -> String) {
        if self.enabled[Category::Calls as usize] {
            self.log(Status::Ok, Category::Calls, &msg());
        }
    }

    fn events_on(&self) -> bool {
        self.enabled[Category::Events as usize]
    }

    /// Whether `function` may be called now; if not, log "Illegal call
    /// sequence" and return false.
    pub fn allowed(&self, function: &str, mask: u32) -> bool {
        if self.state.is_in(mask) {
            return true;
        }
        self.error(&format!(
            "Illegal call sequence: {function} is not allowed in state {} (allowed in: {})",
            self.state.name(),
            mask_names(mask)
        ));
        false
    }

    /// An internal failure (a panic caught at the boundary): log it, enter the
    /// Error state.
    pub fn internal_error(&mut self, function: &str, what: &str) -> Status {
        self.state = MachineState::Error;
        self.error(&format!("{function}: internal error: {what}"))
    }

    /// Current time (s).
    pub fn time(&self) -> f64 {
        self.start_time + self.model.as_ref().map_or(0.0, |m| m.time())
    }

    // ---- logging ----

    /// `fmi2SetDebugLogging`.
    pub fn set_debug_logging(&mut self, on: bool, categories: &[&str]) -> Status {
        if !self.allowed("fmi2SetDebugLogging", state::SET_DEBUG_LOGGING) {
            return Status::Error;
        }
        let mut idx = Vec::with_capacity(categories.len());
        for c in categories {
            match LOG_CATEGORIES.iter().position(|(n, _)| n == c) {
                Some(i) => idx.push(i),
                None => {
                    let known: Vec<&str> = LOG_CATEGORIES.iter().map(|(n, _)| *n).collect();
                    return self.error(&format!(
                        "fmi2SetDebugLogging: unknown log category `{c}` (declared: {})",
                        known.join(", ")
                    ));
                }
            }
        }
        if idx.is_empty() {
            self.enabled = [on; LOG_CATEGORIES.len()];
        } else {
            for i in idx {
                self.enabled[i] = on;
            }
        }
        self.log_call(|| format!("fmi2SetDebugLogging(loggingOn={on}, categories={categories:?})"));
        Status::Ok
    }

    // ---- life cycle ----

    /// `fmi2SetupExperiment`.
    pub fn setup_experiment(&mut self, start: f64, stop: Option<f64>) -> Status {
        if !self.allowed("fmi2SetupExperiment", state::SETUP_EXPERIMENT) {
            return Status::Error;
        }
        self.log_call(|| format!("fmi2SetupExperiment(startTime={start}, stopTime={stop:?})"));
        if !start.is_finite() {
            return self.error(&format!(
                "fmi2SetupExperiment: startTime must be finite, got {start}"
            ));
        }
        if let Some(s) = stop {
            if !s.is_finite() || s < start {
                return self.error(&format!(
                    "fmi2SetupExperiment: stopTime = {s} must be finite and >= startTime = {start}"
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

    /// Build the model from the values if there is none, and compute the
    /// outputs if they are stale.
    fn refresh(&mut self, function: &str) -> Status {
        if self.outputs_fresh {
            return Status::Ok;
        }
        if self.model.is_none() {
            match FmuModel::new(&self.values) {
                Ok(m) => self.model = Some(m),
                Err(e) => {
                    return self.error(&format!(
                        "{function}: the parameters are not consistent: {e}"
                    ))
                }
            }
        }
        let m = self.model.as_mut().expect("built above");
        if let Err(e) = m.write_outputs(&mut self.values) {
            return self.error(&format!(
                "{function}: evaluating the outputs at t = {} failed: {e}",
                self.time()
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
            let m = self.model.as_ref().expect("refreshed");
            let c = m.config();
            let src = if c.external_reference {
                "the pilot's command inputs cmd.*".to_string()
            } else {
                format!(
                    "the trajectory ({} waypoints, {} s)",
                    c.trajectory.waypoints().len(),
                    c.trajectory.duration()
                )
            };
            self.log(
                Status::Ok,
                Category::Events,
                &format!(
                    "initialized: scheme {}, reference from {src}, internal step {} s",
                    c.params.scheme, c.dt
                ),
            );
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
    /// restored (the logging settings are kept).
    pub fn reset(&mut self) -> Status {
        if !self.allowed("fmi2Reset", state::RESET) {
            return Status::Error;
        }
        self.log_call(|| "fmi2Reset()".into());
        self.state = MachineState::Instantiated;
        self.values = table().start_values();
        self.model = None;
        self.outputs_fresh = false;
        self.start_time = 0.0;
        self.stop_time = None;
        Status::Ok
    }

    // ---- values ----

    fn lookup(&self, function: &str, r: u32, types: &[VarType]) -> Result<usize, Status> {
        let Some(i) = table().position(r) else {
            return Err(self.error(&format!("{function}: unknown value reference {r}")));
        };
        let v = &table().variables()[i];
        if !types.contains(&v.ty) {
            return Err(self.error(&format!(
                "{function}: `{}` (value reference {r}) is of type {}",
                v.name,
                v.ty.name()
            )));
        }
        Ok(i)
    }

    /// Read the values of `vrs` of the given types into `out` via `put`.
    fn get_values(
        &mut self,
        function: &str,
        vrs: &[u32],
        types: &[VarType],
        mut put: impl FnMut(usize, f64),
    ) -> Status {
        if !self.allowed(function, state::GET_VALUES) {
            return Status::Error;
        }
        self.log_call(|| format!("{function}(vr={vrs:?})"));
        if vrs.is_empty() {
            return Status::Ok;
        }
        // Two passes over `vrs` (check, then read) instead of a list of
        // indices: reading values must not allocate.
        let mut reads_outputs = false;
        for &r in vrs {
            match self.lookup(function, r, types) {
                Ok(i) => reads_outputs |= table().variables()[i].causality == Causality::Output,
                Err(s) => return s,
            }
        }
        if reads_outputs
            && matches!(
                self.state,
                MachineState::InitializationMode | MachineState::StepComplete
            )
        {
            let s = self.refresh(function);
            if s != Status::Ok {
                return s;
            }
        }
        for (k, &r) in vrs.iter().enumerate() {
            if let Some(i) = table().position(r) {
                put(k, self.values.as_slice()[i]);
            }
        }
        Status::Ok
    }

    /// `fmi2GetReal`.
    pub fn get_real(&mut self, vrs: &[u32], out: &mut [f64]) -> Status {
        self.get_values("fmi2GetReal", vrs, &[VarType::Real], |k, x| out[k] = x)
    }

    /// `fmi2GetInteger` (Integer and Enumeration variables).
    pub fn get_integer(&mut self, vrs: &[u32], out: &mut [i32]) -> Status {
        self.get_values(
            "fmi2GetInteger",
            vrs,
            &[VarType::Integer, VarType::Enumeration],
            |k, x| out[k] = x as i32,
        )
    }

    /// `fmi2GetBoolean`.
    pub fn get_boolean(&mut self, vrs: &[u32], out: &mut [i32]) -> Status {
        self.get_values("fmi2GetBoolean", vrs, &[VarType::Boolean], |k, x| {
            out[k] = if x != 0.0 { fmi2True } else { fmi2False }
        })
    }

    /// `fmi2GetString`: there are no String variables.
    pub fn get_string(&mut self, vrs: &[u32]) -> Status {
        self.get_values("fmi2GetString", vrs, &[], |_, _| {})
    }

    /// Set `vrs` to the values `val(0..vrs.len())` (as `f64`): every value is
    /// checked first, and on any error nothing is changed. Allocation-free.
    fn set_values(
        &mut self,
        function: &str,
        vrs: &[u32],
        val: impl Fn(usize) -> f64,
        types: &[VarType],
    ) -> Status {
        if !self.allowed(function, state::SET_REAL) {
            return Status::Error;
        }
        self.log_call(|| {
            let vals: Vec<f64> = (0..vrs.len()).map(&val).collect();
            format!("{function}(vr={vrs:?}, value={vals:?})")
        });
        if vrs.is_empty() {
            return Status::Ok;
        }
        let mut params = false;
        let mut inputs = false;
        for (k, &r) in vrs.iter().enumerate() {
            let i = match self.lookup(function, r, types) {
                Ok(i) => i,
                Err(s) => return s,
            };
            let v = &table().variables()[i];
            if let Err(why) = v.settable_in(self.state) {
                return self.error(&format!("{function}: {why}"));
            }
            if let Err(why) = v.check_value(val(k)) {
                return self.error(&format!("{function}: {why}; the value was not set"));
            }
            match v.causality {
                Causality::Parameter => params = true,
                Causality::Input => inputs = true,
                Causality::Output => unreachable!("refused by settable_in"),
            }
        }
        let retune = params && self.state == MachineState::StepComplete;
        if retune {
            self.rollback
                .as_mut_slice()
                .copy_from_slice(self.values.as_slice());
        }
        for (k, &r) in vrs.iter().enumerate() {
            if let Some(i) = table().position(r) {
                self.values.as_mut_slice()[i] = val(k);
            }
        }
        self.outputs_fresh = false;
        match self.state {
            MachineState::StepComplete => {
                let m = self.model.as_mut().expect("a model in StepComplete");
                if retune {
                    if let Err(e) = m.retune(&self.values) {
                        self.values
                            .as_mut_slice()
                            .copy_from_slice(self.rollback.as_slice());
                        return self.error(&format!(
                            "{function}: the tuned parameters are not consistent: {e}; nothing was set"
                        ));
                    }
                }
                if inputs {
                    m.set_command(&self.values);
                }
            }
            _ => self.model = None,
        }
        Status::Ok
    }

    /// `fmi2SetReal`.
    pub fn set_real(&mut self, vrs: &[u32], vals: &[f64]) -> Status {
        self.set_values("fmi2SetReal", vrs, |k| vals[k], &[VarType::Real])
    }

    /// `fmi2SetInteger` (Integer and Enumeration variables).
    pub fn set_integer(&mut self, vrs: &[u32], vals: &[i32]) -> Status {
        self.set_values(
            "fmi2SetInteger",
            vrs,
            |k| f64::from(vals[k]),
            &[VarType::Integer, VarType::Enumeration],
        )
    }

    /// `fmi2SetBoolean` (any non-zero value is true).
    pub fn set_boolean(&mut self, vrs: &[u32], vals: &[i32]) -> Status {
        self.set_values(
            "fmi2SetBoolean",
            vrs,
            |k| f64::from(u8::from(vals[k] != 0)),
            &[VarType::Boolean],
        )
    }

    /// `fmi2SetString`: there are no String variables.
    pub fn set_string(&mut self, vrs: &[u32]) -> Status {
        self.set_values("fmi2SetString", vrs, |_| 0.0, &[])
    }

    // ---- stepping ----

    /// `fmi2DoStep`.
    pub fn do_step(&mut self, tc: f64, h: f64) -> Status {
        if !self.allowed("fmi2DoStep", state::DO_STEP) {
            return Status::Error;
        }
        self.log_call(|| {
            format!("fmi2DoStep(currentCommunicationPoint={tc}, communicationStepSize={h})")
        });
        let t = self.time();
        if !(tc.is_finite() && (tc - t).abs() <= time_tolerance(t)) {
            return self.error(&format!(
                "fmi2DoStep: currentCommunicationPoint = {tc} is not the FMU's time {t}"
            ));
        }
        if !(h.is_finite() && h > 0.0) {
            return self.error(&format!(
                "fmi2DoStep: communicationStepSize must be finite and > 0, got {h}"
            ));
        }
        if let Some(stop) = self.stop_time {
            if tc + h > stop + time_tolerance(stop) {
                return self.error(&format!(
                    "fmi2DoStep: the step to {} goes past the stop time {stop}",
                    tc + h
                ));
            }
        }
        // Build the model if parameters were set. The outputs at the step's
        // start are needed only for the event message (k before the step):
        // otherwise inputs set since the last step would have them
        // recomputed for nothing.
        if (self.model.is_none() || self.events_on()) && self.refresh("fmi2DoStep") != Status::Ok {
            return Status::Error;
        }
        let k_before = self.values.get(vr::K);
        let target = tc + h - self.start_time;
        let m = self.model.as_mut().expect("a model in StepComplete");
        if let Err(e) = m.do_step_until(&self.values, target) {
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
            return Status::Error;
        }
        if self.events_on() {
            let k = self.values.get(vr::K);
            if (k > 0.0) != (k_before > 0.0) {
                let msg = if k > 0.0 {
                    format!(
                        "t = {:.6} s: rho = {:.6} fell below rho_bar = {}: the singularity avoidance is active (k > 0)",
                        self.time(),
                        self.values.get(vr::RHO),
                        self.values.get(vr::RHO_BAR)
                    )
                } else {
                    format!(
                        "t = {:.6} s: rho = {:.6} is back above rho_bar = {} (k = 0)",
                        self.time(),
                        self.values.get(vr::RHO),
                        self.values.get(vr::RHO_BAR)
                    )
                };
                self.log(Status::Ok, Category::Events, &msg);
            }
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

    // ---- status ----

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

    // ---- FMU state ----

    /// `fmi2GetFMUstate`: a snapshot of everything.
    pub fn get_fmu_state(&mut self) -> Result<Snapshot, Status> {
        if !self.allowed("fmi2GetFMUstate", state::FMU_STATE) {
            return Err(Status::Error);
        }
        self.log_call(|| format!("fmi2GetFMUstate() at t = {}", self.time()));
        Ok(Snapshot::new(
            self.state,
            self.values.clone(),
            self.start_time,
            self.stop_time,
            self.model.as_ref().map(|m| m.snapshot()),
        ))
    }

    /// `fmi2SetFMUstate`: continue from `s` (made by this or another instance of
    /// this FMU). On error nothing changes.
    pub fn set_fmu_state(&mut self, s: &Snapshot) -> Status {
        if !self.allowed("fmi2SetFMUstate", state::FMU_STATE) {
            return Status::Error;
        }
        self.log_call(|| "fmi2SetFMUstate()".into());
        let model = match &s.model {
            Some(ms) => {
                let built = FmuModel::new(&s.values).and_then(|mut m| m.restore(ms).map(|_| m));
                match built {
                    Ok(m) => Some(m),
                    Err(e) => {
                        return self.error(&format!(
                            "fmi2SetFMUstate: the saved state cannot be restored: {e}"
                        ))
                    }
                }
            }
            None => None,
        };
        self.state = s.state;
        self.values = s.values.clone();
        self.start_time = s.start_time;
        self.stop_time = s.stop_time;
        self.outputs_fresh = !matches!(
            s.state,
            MachineState::Instantiated
                | MachineState::InitializationMode
                | MachineState::StepComplete
        );
        self.model = if s.state == MachineState::InitializationMode
            || s.state == MachineState::Instantiated
        {
            None
        } else {
            model
        };
        Status::Ok
    }

    /// Check that a function on an FMU state may be called now.
    pub fn state_call_allowed(&self, function: &str) -> bool {
        self.allowed(function, state::FMU_STATE)
    }

    /// `fmi2DeSerializeFMUstate`: parse a serialized state.
    pub fn deserialize(&mut self, bytes: &[u8]) -> Result<Snapshot, Status> {
        if !self.allowed("fmi2DeSerializeFMUstate", state::FMU_STATE) {
            return Err(Status::Error);
        }
        self.log_call(|| format!("fmi2DeSerializeFMUstate({} bytes)", bytes.len()));
        Snapshot::from_bytes(bytes)
            .map_err(|e| self.error(&format!("fmi2DeSerializeFMUstate: refused: {e}")))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::resolver::Scheme;

    fn capture() -> Instance {
        Instance::new("test", Logger::Capture(Default::default()), false)
    }

    fn started() -> Instance {
        let mut i = capture();
        assert_eq!(i.setup_experiment(0.0, Some(12.0)), Status::Ok);
        assert_eq!(i.enter_initialization_mode(), Status::Ok);
        assert_eq!(i.exit_initialization_mode(), Status::Ok);
        i
    }

    fn last_error(i: &Instance) -> String {
        i.captured()
            .iter()
            .rev()
            .find(|r| r.status == Status::Error)
            .map(|r| r.message.clone())
            .unwrap_or_default()
    }

    #[test]
    fn a_call_in_the_wrong_state_is_an_illegal_call_sequence_and_changes_nothing() {
        let mut i = capture();
        assert_eq!(i.do_step(0.0, 0.01), Status::Error);
        assert!(last_error(&i).starts_with("Illegal call sequence: fmi2DoStep"));
        assert_eq!(i.state(), MachineState::Instantiated);
        let mut out = [0.0];
        assert_eq!(i.get_real(&[vr::RHO], &mut out), Status::Error);
        assert_eq!(i.exit_initialization_mode(), Status::Error);
        assert_eq!(i.cancel_step(), Status::Error);
        // Still usable.
        assert_eq!(i.enter_initialization_mode(), Status::Ok);
        assert_eq!(i.exit_initialization_mode(), Status::Ok);
        assert_eq!(i.do_step(0.0, 0.01), Status::Ok);
    }

    #[test]
    fn refused_values_are_logged_and_leave_the_instance_usable() {
        let mut i = started();
        assert_eq!(i.set_real(&[vr::CMD], &[f64::NAN]), Status::Error);
        assert!(last_error(&i).contains("finite"));
        assert_eq!(i.set_real(&[vr::R], &[2.0]), Status::Error);
        assert!(last_error(&i).contains("fixed parameter"));
        assert_eq!(i.set_real(&[vr::RHO_BAR], &[-1.0]), Status::Error);
        assert_eq!(i.set_real(&[vr::RHO], &[1.0]), Status::Error);
        assert_eq!(i.set_real(&[9999], &[1.0]), Status::Error);
        assert!(last_error(&i).contains("unknown value reference 9999"));
        assert_eq!(i.set_integer(&[vr::SCHEME], &[17]), Status::Error);
        assert_eq!(i.set_real(&[vr::SCHEME], &[1.0]), Status::Error);
        assert_eq!(i.state(), MachineState::StepComplete);
        assert_eq!(i.do_step(0.0, 0.01), Status::Ok);
        // A tunable parameter at a communication point is accepted.
        assert_eq!(i.set_real(&[vr::RHO_BAR], &[1.5]), Status::Ok);
        assert_eq!(i.do_step(0.01, 0.01), Status::Ok);
    }

    #[test]
    fn an_atomic_set_changes_nothing_when_one_value_is_bad() {
        let mut i = capture();
        assert_eq!(i.set_real(&[vr::R, vr::DT], &[2.0, -1.0]), Status::Error);
        assert_eq!(i.values().get(vr::R), 1.0);
    }

    #[test]
    fn inconsistent_parameters_keep_initialization_mode() {
        let mut i = capture();
        i.enter_initialization_mode();
        // Two waypoints at the same place are fine, but a zero-length arm is
        // refused by the range; an n_waypoints beyond 8 by the maximum.
        assert_eq!(i.set_integer(&[vr::N_WAYPOINTS], &[9]), Status::Error);
        assert_eq!(i.set_real(&[vr::LINK], &[0.0]), Status::Error);
        assert_eq!(i.exit_initialization_mode(), Status::Ok);
    }

    #[test]
    fn debug_logging_accepts_declared_categories_only() {
        let mut i = capture();
        assert_eq!(i.set_debug_logging(true, &["logCalls"]), Status::Ok);
        assert_eq!(i.set_debug_logging(true, &["logNonsense"]), Status::Error);
        assert!(last_error(&i).contains("unknown log category `logNonsense`"));
        i.enter_initialization_mode();
        assert!(i
            .captured()
            .iter()
            .any(|r| r.category == "logCalls" && r.message == "fmi2EnterInitializationMode()"));
    }

    #[test]
    fn reset_then_rerun_is_the_first_run() {
        let run = |i: &mut Instance| {
            let mut v = [0.0; 2];
            for n in 0..200 {
                assert_eq!(i.do_step(n as f64 * 0.01, 0.01), Status::Ok);
            }
            i.get_real(&[vr::Q, vr::RHO], &mut v);
            v.map(f64::to_bits)
        };
        let mut i = capture();
        i.set_integer(&[vr::SCHEME], &[Scheme::RobustTaskPriority as i32]);
        i.enter_initialization_mode();
        i.exit_initialization_mode();
        let first = run(&mut i);
        assert_eq!(i.reset(), Status::Ok);
        assert_eq!(i.values().get(vr::SCHEME), Scheme::Dexterous as u32 as f64);
        i.set_integer(&[vr::SCHEME], &[Scheme::RobustTaskPriority as i32]);
        i.enter_initialization_mode();
        i.exit_initialization_mode();
        assert_eq!(run(&mut i), first);
    }

    #[test]
    fn stepping_past_the_stop_time_or_from_the_wrong_time_is_refused() {
        let mut i = started();
        assert_eq!(i.do_step(0.5, 0.01), Status::Error);
        assert!(last_error(&i).contains("is not the FMU's time"));
        assert_eq!(i.do_step(0.0, 13.0), Status::Error);
        assert_eq!(i.do_step(0.0, 0.0), Status::Error);
        assert_eq!(i.state(), MachineState::StepComplete);
    }

    #[test]
    fn unsupported_functions_say_so() {
        let mut i = started();
        assert_eq!(i.get_directional_derivative(), Status::Error);
        assert!(last_error(&i).contains("not supported"));
        assert_eq!(i.set_real_input_derivatives(), Status::Error);
        assert_eq!(i.get_real_output_derivatives(), Status::Error);
        let mut t = -1.0;
        assert_eq!(
            i.get_real_status(fmi2LastSuccessfulTime, &mut t),
            Status::Ok
        );
        assert_eq!(t, 0.0);
        assert_eq!(i.get_status(fmi2DoStepStatus), Status::Discard);
    }

    #[test]
    fn fmu_state_restores_into_another_instance() {
        let mut a = started();
        for n in 0..100 {
            a.do_step(n as f64 * 0.01, 0.01);
        }
        let s = a.get_fmu_state().unwrap();
        let bytes = s.to_bytes();
        let mut b = capture();
        let s2 = b.deserialize(&bytes).unwrap();
        assert_eq!(b.set_fmu_state(&s2), Status::Ok);
        assert_eq!(b.state(), MachineState::StepComplete);
        for n in 100..200 {
            assert_eq!(a.do_step(n as f64 * 0.01, 0.01), Status::Ok);
            assert_eq!(b.do_step(n as f64 * 0.01, 0.01), Status::Ok);
        }
        let (mut x, mut y) = ([0.0; 3], [0.0; 3]);
        a.get_real(&[vr::Q, vr::RHO, vr::QDOT_REF + 3], &mut x);
        b.get_real(&[vr::Q, vr::RHO, vr::QDOT_REF + 3], &mut y);
        assert_eq!(x.map(f64::to_bits), y.map(f64::to_bits));
        let mut bad = bytes.clone();
        bad[8] = 9;
        assert!(b.deserialize(&bad).is_err());
        assert!(last_error(&b).contains("refused"));
    }
}
