//! One FMU instance of any model: the state machine, the value store,
//! the FMU states it owns, and the running model. Every FMI function
//! is a method of [`Instance`] returning a [`Status`]; the exported C
//! functions ([`super::functions`]) only convert pointers. The methods are
//! kept by concept:
//!
//! | file | content |
//! |---|---|
//! | `mod.rs` | the instance, its logging and the check of a call's machine state |
//! | `life_cycle.rs` | experiment times, initialization mode (building the model), terminate, reset |
//! | `values.rs` | `fmi2Get*` / `fmi2Set*` |
//! | `step.rs` | `fmi2DoStep` and the step functions this FMU does not support |
//! | `status.rs` | `fmi2Get*Status` |
//! | `fmu_states.rs` | FMU states: get, set, free, serialize |
//!
//! # Errors
//! Every error is logged through the host's logger (category
//! `logStatusError`, always on). Two kinds:
//! - a refused request (a call in the wrong state, an unknown value reference,
//!   a value that is NaN or out of range, a parameter that cannot be set now,
//!   an inconsistent set of parameters at `fmi2ExitInitializationMode`, a
//!   step that cannot be taken in bounded work, a foreign or forged saved
//!   state): `fmi2Error`, and nothing changes: the instance stays in its state
//!   and can be used further;
//! - a model failure during a step (a non-finite rate or output):
//!   `fmi2Error`, and the instance enters the Error state, from which
//!   `fmi2SetFMUstate`, `fmi2Reset` and `fmi2FreeInstance` lead out.

use std::ffi::CString;

use crate::fmi::types::Status;

use super::logging::{log_categories, Category, LogRecord, Logger, N_CATEGORIES};
use super::model::{Model, ModelDefinition};
use super::serialize::Snapshot;
use super::state::{self, mask_names, MachineState};
use super::variables::{Causality, Values, VariableTable};
use super::xml::{fnv1a, guid_of, FNV_BASIS};

mod fmu_states;
mod life_cycle;
mod status;
mod step;
mod values;

/// One FMU instance.
#[derive(Debug)]
pub struct Instance {
    def: Box<dyn ModelDefinition>,
    guid: String,
    guid_hash: u64,
    outputs: Vec<u32>,
    name: CString,
    logger: Logger,
    enabled: [bool; N_CATEGORIES],
    state: MachineState,
    values: Values,
    /// The values before an `fmi2Set*` that retunes parameters while stepping
    /// (restored if the retuned model is refused), or the outputs before they
    /// are recomputed (restored if one is not finite); kept so that neither
    /// allocates.
    rollback: Values,
    /// The outputs before a step, for the model's events.
    before: Values,
    model: Option<Box<dyn Model>>,
    outputs_fresh: bool,
    start_time: f64,
    stop_time: Option<f64>,
    /// The FMU states this instance handed out (released with it). Boxed:
    /// a handle is the address of its box, which must not move when the list
    /// grows.
    #[allow(clippy::vec_box)]
    fmu_states: Vec<Box<Snapshot>>,
}

fn time_tolerance(t: f64) -> f64 {
    1e-9 * (1.0 + t.abs())
}

impl Instance {
    /// A new instance of the model `def`, named `name` (not empty), logging to
    /// `logger`, with all categories on when `logging_on`.
    pub fn new(
        def: Box<dyn ModelDefinition>,
        name: &str,
        logger: Logger,
        logging_on: bool,
    ) -> Instance {
        let guid = guid_of(def.as_ref());
        let t = def.variables();
        let outputs = t
            .variables()
            .iter()
            .filter(|v| v.causality == Causality::Output)
            .map(|v| v.vr)
            .collect();
        let values = t.start_values();
        Instance {
            guid_hash: fnv1a(guid.as_bytes(), FNV_BASIS),
            guid,
            outputs,
            name: CString::new(name.replace('\0', " ")).unwrap_or_default(),
            logger,
            enabled: [logging_on; N_CATEGORIES],
            state: MachineState::Instantiated,
            rollback: values.clone(),
            before: values.clone(),
            values,
            model: None,
            outputs_fresh: false,
            start_time: 0.0,
            stop_time: None,
            fmu_states: Vec::new(),
            def,
        }
    }

    /// The model's definition.
    pub fn definition(&self) -> &dyn ModelDefinition {
        self.def.as_ref()
    }

    /// The FMU's GUID.
    pub fn guid(&self) -> &str {
        &self.guid
    }

    fn table(&self) -> &VariableTable {
        self.def.variables()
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

    /// `fmi2SetDebugLogging`.
    pub fn set_debug_logging(&mut self, on: bool, categories: &[&str]) -> Status {
        if !self.allowed("fmi2SetDebugLogging", state::SET_DEBUG_LOGGING) {
            return Status::Error;
        }
        let cats = log_categories("");
        let mut idx = Vec::with_capacity(categories.len());
        for c in categories {
            match cats.iter().position(|(n, _)| n == c) {
                Some(i) => idx.push(i),
                None => {
                    let known: Vec<&str> = cats.iter().map(|(n, _)| *n).collect();
                    return self.error(&format!(
                        "fmi2SetDebugLogging: unknown log category `{c}` (declared: {})",
                        known.join(", ")
                    ));
                }
            }
        }
        if idx.is_empty() {
            self.enabled = [on; N_CATEGORIES];
        } else {
            for i in idx {
                self.enabled[i] = on;
            }
        }
        self.log_call(|| format!("fmi2SetDebugLogging(loggingOn={on}, categories={categories:?})"));
        Status::Ok
    }
}
