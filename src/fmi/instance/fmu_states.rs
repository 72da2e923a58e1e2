//! FMU states (FMI 2.0 Sec. 2.1.8): the snapshots an instance hands out and
//! owns, restoring one after checking all of it, and their serialized form
//! ([`crate::fmi::serialize`]).

use crate::fmi::types::*;

use super::{time_tolerance, Instance};
use crate::fmi::model::Model;
use crate::fmi::serialize::Snapshot;
use crate::fmi::state::{self, MachineState};

impl Instance {
    /// The snapshot of the current state.
    pub fn snapshot(&self) -> Snapshot {
        Snapshot {
            state: self.state,
            values: self.values.clone(),
            start_time: self.start_time,
            stop_time: self.stop_time,
            model: self.model.as_ref().map(|m| {
                let mut b = Vec::new();
                m.save_state(&mut b);
                b
            }),
        }
    }

    /// The FMU state behind the handle `p`, if this instance handed it out
    /// and has not freed it (found by address: `p` is never dereferenced).
    pub fn fmu_state(&self, p: fmi2FMUstate) -> Option<&Snapshot> {
        self.fmu_states
            .iter()
            .find(|s| std::ptr::eq(&***s, p as *const Snapshot))
            .map(|s| &**s)
    }

    /// Number of FMU states this instance holds.
    pub fn n_fmu_states(&self) -> usize {
        self.fmu_states.len()
    }

    /// Store `snap` in the FMU state `existing` if it is one of this
    /// instance's, else in a new one; returns its handle.
    fn store(&mut self, existing: fmi2FMUstate, snap: Snapshot) -> fmi2FMUstate {
        let slot = self
            .fmu_states
            .iter_mut()
            .find(|s| std::ptr::eq(&***s, existing as *const Snapshot));
        match slot {
            Some(s) => {
                **s = snap;
                &mut **s as *mut Snapshot as fmi2FMUstate
            }
            None => {
                let mut b = Box::new(snap);
                let p = &mut *b as *mut Snapshot as fmi2FMUstate;
                self.fmu_states.push(b);
                p
            }
        }
    }

    /// `fmi2GetFMUstate`: save everything into `existing` (when it is one of
    /// this instance's states) or a new state; returns its handle.
    pub fn get_fmu_state(&mut self, existing: fmi2FMUstate) -> Result<fmi2FMUstate, Status> {
        if !self.allowed("fmi2GetFMUstate", state::FMU_STATE) {
            return Err(Status::Error);
        }
        self.log_call(|| format!("fmi2GetFMUstate() at t = {}", self.time()));
        let snap = self.snapshot();
        Ok(self.store(existing, snap))
    }

    /// `fmi2FreeFMUstate`: release a state of this instance (NULL is fine).
    pub fn free_fmu_state(&mut self, p: fmi2FMUstate) -> Status {
        if !self.allowed("fmi2FreeFMUstate", state::FMU_STATE) {
            return Status::Error;
        }
        if p.is_null() {
            return Status::Ok;
        }
        match self
            .fmu_states
            .iter()
            .position(|s| std::ptr::eq(&**s, p as *const Snapshot))
        {
            Some(i) => {
                self.fmu_states.swap_remove(i);
                Status::Ok
            }
            None => self.error(
                "fmi2FreeFMUstate: *FMUstate is not a state of this instance (or already freed)",
            ),
        }
    }

    /// `fmi2SetFMUstate` from the handle `p`.
    pub fn set_fmu_state_handle(&mut self, p: fmi2FMUstate) -> Status {
        if !self.allowed("fmi2SetFMUstate", state::FMU_STATE) {
            return Status::Error;
        }
        let Some(i) = self
            .fmu_states
            .iter()
            .position(|s| std::ptr::eq(&**s, p as *const Snapshot))
        else {
            return self.error(
                "fmi2SetFMUstate: FMUstate is NULL or not a state of this instance (or freed)",
            );
        };
        // Taken out for the restore (which borrows the instance), put back.
        let s = self.fmu_states.swap_remove(i);
        let status = self.set_fmu_state(&s);
        self.fmu_states.push(s);
        status
    }

    /// `fmi2SetFMUstate`: continue from `s`. Everything in it is checked as if
    /// the host had set it: the machine state must be one this FMU can be in
    /// (with a model state exactly when it has a running model), every value
    /// must pass the table's checks and the model's validation, and the model
    /// state the model's restore. On error nothing changes.
    pub fn set_fmu_state(&mut self, s: &Snapshot) -> Status {
        if !self.allowed("fmi2SetFMUstate", state::FMU_STATE) {
            return Status::Error;
        }
        self.log_call(|| "fmi2SetFMUstate()".into());
        match self.restored(s) {
            Ok(model) => {
                self.state = s.state;
                self.values
                    .as_mut_slice()
                    .copy_from_slice(s.values.as_slice());
                self.start_time = s.start_time;
                self.stop_time = s.stop_time;
                self.outputs_fresh =
                    matches!(s.state, MachineState::Terminated | MachineState::Error);
                self.model = model;
                Status::Ok
            }
            Err(e) => self.error(&format!(
                "fmi2SetFMUstate: the saved state cannot be restored: {e}; nothing changed"
            )),
        }
    }

    /// The model a saved state continues with, after checking all of it.
    fn restored(&self, s: &Snapshot) -> Result<Option<Box<dyn Model>>, String> {
        use MachineState as M;
        let needs_model = match s.state {
            M::Instantiated => Some(false),
            M::StepComplete | M::Terminated => Some(true),
            M::InitializationMode | M::Error => None,
            M::StepInProgress | M::StepFailed | M::StepCanceled => {
                return Err(format!(
                    "machine state {} is never entered by this FMU",
                    s.state.name()
                ))
            }
        };
        if let Some(needed) = needs_model {
            if needed != s.model.is_some() {
                return Err(format!(
                    "a state saved in {} {} a model state",
                    s.state.name(),
                    if needed {
                        "must carry"
                    } else {
                        "must not carry"
                    }
                ));
            }
        }
        if !s.start_time.is_finite() {
            return Err(format!("start time {:e} is not finite", s.start_time));
        }
        if let Some(stop) = s.stop_time {
            if !(stop.is_finite() && stop >= s.start_time) {
                return Err(format!(
                    "stop time {stop:e} is not finite and >= the start time"
                ));
            }
        }
        let t = self.def.variables();
        t.check_values(&s.values)?;
        let Some(bytes) = &s.model else {
            return Ok(None);
        };
        self.def.validate(&s.values)?;
        let mut m = self.def.initialize(&s.values).map_err(|e| e.to_string())?;
        m.restore_state(bytes)?;
        if let Some(stop) = s.stop_time {
            let t_abs = s.start_time + m.time();
            if t_abs.is_nan() || t_abs > stop + time_tolerance(stop) {
                return Err(format!("its time {t_abs:e} is past its stop time {stop}"));
            }
        }
        // In InitializationMode too: the model built there for the outputs
        // is kept, so the restored instance saves the same state again.
        Ok(Some(m))
    }

    /// `fmi2SerializedFMUstateSize`.
    pub fn serialized_size(&self, p: fmi2FMUstate) -> Result<usize, Status> {
        const F: &str = "fmi2SerializedFMUstateSize";
        if !self.allowed(F, state::FMU_STATE) {
            return Err(Status::Error);
        }
        self.fmu_state(p)
            .map(Snapshot::serialized_len)
            .ok_or_else(|| {
                self.error(&format!(
                    "{F}: FMUstate is NULL or not a state of this instance"
                ))
            })
    }

    /// `fmi2SerializeFMUstate` into `out` (of the size given by
    /// [`Instance::serialized_size`]).
    pub fn serialize(&self, p: fmi2FMUstate, out: Option<&mut [u8]>) -> Status {
        const F: &str = "fmi2SerializeFMUstate";
        if !self.allowed(F, state::FMU_STATE) {
            return Status::Error;
        }
        let Some(s) = self.fmu_state(p) else {
            return self.error(&format!(
                "{F}: FMUstate is NULL or not a state of this instance"
            ));
        };
        let Some(out) = out else {
            return self.error(&format!("{F}: argument serializedState must not be NULL"));
        };
        if out.len() != s.serialized_len() {
            return self.error(&format!(
                "{F}: size = {}, but the state takes {} bytes (fmi2SerializedFMUstateSize)",
                out.len(),
                s.serialized_len()
            ));
        }
        out.copy_from_slice(&s.to_bytes(self.guid_hash));
        Status::Ok
    }

    /// `fmi2DeSerializeFMUstate`: parse a serialized state into `existing`
    /// (when it is one of this instance's) or a new state. The blob's framing
    /// is checked here, its contents by `fmi2SetFMUstate`.
    pub fn deserialize(
        &mut self,
        bytes: &[u8],
        existing: fmi2FMUstate,
    ) -> Result<fmi2FMUstate, Status> {
        if !self.allowed("fmi2DeSerializeFMUstate", state::FMU_STATE) {
            return Err(Status::Error);
        }
        self.log_call(|| format!("fmi2DeSerializeFMUstate({} bytes)", bytes.len()));
        match Snapshot::from_bytes(bytes, self.guid_hash, self.table().len()) {
            Ok(s) => Ok(self.store(existing, s)),
            Err(e) => Err(self.error(&format!("fmi2DeSerializeFMUstate: refused: {e}"))),
        }
    }

    /// The serialized form of the current state (for tests and tools).
    pub fn serialize_now(&self) -> Vec<u8> {
        self.snapshot().to_bytes(self.guid_hash)
    }

    /// The hash of the GUID written into serialized states.
    pub fn guid_hash(&self) -> u64 {
        self.guid_hash
    }
}
