//! Reading and writing variables (`fmi2Get*` / `fmi2Set*`, FMI 2.0 Sec.
//! 2.1.7): every value of a call is checked against the variable table before
//! any is set; parameters set on a running model retune it, and are rolled
//! back if the model refuses them. Allocation-free.

use std::os::raw::c_char;

use crate::fmi::types::*;

use super::Instance;
use crate::fmi::state::{self, MachineState};
use crate::fmi::variables::{Causality, VarType, Variable};

impl Instance {
    fn lookup(&self, function: &str, r: u32, ty: VarType) -> Result<&Variable, Status> {
        let Some(v) = self.table().get(r) else {
            return Err(self.error(&format!("{function}: unknown value reference {r}")));
        };
        if v.ty != ty {
            return Err(self.error(&format!(
                "{function}: `{}` (value reference {r}) is of type {}",
                v.name,
                v.ty.name()
            )));
        }
        Ok(v)
    }

    /// Read the values of `vrs` of type `ty` into `out` via `put`.
    fn get_values(
        &mut self,
        function: &str,
        vrs: &[u32],
        ty: VarType,
        mut put: impl FnMut(usize, f64, &Variable),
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
            match self.lookup(function, r, ty) {
                Ok(v) => reads_outputs |= v.causality == Causality::Output,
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
        let t = self.def.variables();
        for (k, &r) in vrs.iter().enumerate() {
            if let Some(v) = t.get(r) {
                put(k, self.values.get(r), v);
            }
        }
        Status::Ok
    }

    /// `fmi2GetReal`.
    pub fn get_real(&mut self, vrs: &[u32], out: &mut [f64]) -> Status {
        self.get_values("fmi2GetReal", vrs, VarType::Real, |k, x, _| out[k] = x)
    }

    /// `fmi2GetInteger`.
    pub fn get_integer(&mut self, vrs: &[u32], out: &mut [i32]) -> Status {
        self.get_values("fmi2GetInteger", vrs, VarType::Integer, |k, x, _| {
            out[k] = x as i32
        })
    }

    /// `fmi2GetBoolean`.
    pub fn get_boolean(&mut self, vrs: &[u32], out: &mut [i32]) -> Status {
        self.get_values("fmi2GetBoolean", vrs, VarType::Boolean, |k, x, _| {
            out[k] = if x != 0.0 { fmi2True } else { fmi2False }
        })
    }

    /// `fmi2GetString`: a pointer to the static text of the current choice
    /// (valid as long as the library is loaded).
    pub fn get_string(&mut self, vrs: &[u32], out: &mut [*const c_char]) -> Status {
        self.get_values("fmi2GetString", vrs, VarType::String, |k, x, v| {
            out[k] = v
                .choices
                .get(x as usize)
                .map_or(c"".as_ptr(), |c| c.as_ptr())
        })
    }

    /// Set `vrs` of type `ty` to the values `val(0..vrs.len())` (as `f64`):
    /// every value is checked first, and on any error nothing is changed.
    /// Allocation-free.
    fn set_values(
        &mut self,
        function: &str,
        vrs: &[u32],
        val: impl Fn(usize) -> f64,
        ty: VarType,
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
            let v = match self.lookup(function, r, ty) {
                Ok(v) => v,
                Err(s) => return s,
            };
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
            self.values.set(r, val(k));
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
                    m.set_inputs(&self.values);
                }
            }
            _ => self.model = None,
        }
        Status::Ok
    }

    /// `fmi2SetReal`.
    pub fn set_real(&mut self, vrs: &[u32], vals: &[f64]) -> Status {
        self.set_values("fmi2SetReal", vrs, |k| vals[k], VarType::Real)
    }

    /// `fmi2SetInteger`.
    pub fn set_integer(&mut self, vrs: &[u32], vals: &[i32]) -> Status {
        self.set_values(
            "fmi2SetInteger",
            vrs,
            |k| f64::from(vals[k]),
            VarType::Integer,
        )
    }

    /// `fmi2SetBoolean` (any non-zero value is true).
    pub fn set_boolean(&mut self, vrs: &[u32], vals: &[i32]) -> Status {
        self.set_values(
            "fmi2SetBoolean",
            vrs,
            |k| f64::from(u8::from(vals[k] != 0)),
            VarType::Boolean,
        )
    }

    /// `fmi2SetString`: `texts[k]` (without its NUL; `None` for a NULL
    /// pointer) must be one of the choices of `vrs[k]`.
    pub fn set_string(&mut self, vrs: &[u32], texts: &[Option<&[u8]>]) -> Status {
        const F: &str = "fmi2SetString";
        if !self.allowed(F, state::SET_OTHER) {
            return Status::Error;
        }
        for (&r, text) in vrs.iter().zip(texts) {
            let v = match self.lookup(F, r, VarType::String) {
                Ok(v) => v,
                Err(s) => return s,
            };
            let Some(text) = text else {
                return self.error(&format!("{F}: the value of `{}` is NULL", v.name));
            };
            if let Err(why) = v.choice_index(text) {
                return self.error(&format!("{F}: {why}; the value was not set"));
            }
        }
        let t = self.def.variables();
        let index = |k: usize| {
            let v = &t.variables()[vrs[k] as usize];
            texts[k].and_then(|s| v.choice_index(s).ok()).unwrap_or(0) as f64
        };
        // Computed before the borrow of `self` for the set.
        let mut idx = [0.0f64; 64];
        if vrs.len() <= idx.len() {
            for (k, x) in idx.iter_mut().enumerate().take(vrs.len()) {
                *x = index(k);
            }
            return self.set_values(F, vrs, |k| idx[k], VarType::String);
        }
        let all: Vec<f64> = (0..vrs.len()).map(index).collect();
        self.set_values(F, vrs, |k| all[k], VarType::String)
    }
}
