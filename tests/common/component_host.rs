//! A minimal in-process FMI 2.0 Co-Simulation host of any model of this crate
//! (`urvm_controller`, `urvm_plant`, ...) through nothing but the exported C
//! functions: the unpacked FMU's `resources/structure.txt` is written under
//! `target/fmu-host/<model>-<GUID>/resources`, its URI given to
//! `fmi2Instantiate`. Used by `tests/alloc_free.rs` and the `fmi` benchmarks
//! (each includes this file and `fmu_host.rs`, whose logger it uses, with
//! `#[path]`). Every call's status is checked: anything but `fmi2OK` panics
//! with the FMU's last message.
#![allow(dead_code)]

use std::ffi::{c_void, CString};

use urvm::fmi::functions::*;
use urvm::fmi::model::ModelDefinition;
use urvm::fmi::types::*;
use urvm::fmus::fmi2Instantiate;

use crate::fmu_host::{last_message, logger};

extern "C" {
    fn calloc(n: usize, size: usize) -> *mut c_void;
    fn free(p: *mut c_void);
}

fn check(function: &str, status: fmi2Status) {
    assert!(
        status == Status::Ok.raw(),
        "{function} returned {status}; the FMU's last message: {}",
        last_message()
    );
}

/// One initialized instance of a model, stepped from time 0.
pub struct Component {
    c: fmi2Component,
    _callbacks: Box<fmi2CallbackFunctions>,
    time: f64,
    stop: f64,
}

impl Component {
    /// Instantiate the model of `def` (its structure and GUID) as `name`, set
    /// up an experiment from 0 to `stop` and initialize it with the start
    /// values.
    pub fn new(def: &dyn ModelDefinition, name: &str, stop: f64) -> Component {
        let guid = urvm::fmi::guid_of(def);
        let dir = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"))
            .join("target/fmu-host")
            .join(format!(
                "{}-{}",
                def.info().model_identifier,
                guid.trim_matches(|c| c == '{' || c == '}')
            ))
            .join("resources");
        std::fs::create_dir_all(&dir).expect("the host's resources folder");
        let file = dir.join(urvm::fmi::structure::STRUCTURE_FILE);
        let text = def.structure().to_text();
        if std::fs::read_to_string(&file).ok().as_deref() != Some(text.as_str()) {
            std::fs::write(&file, text).expect("the host's structure file");
        }
        // The model's other resources (the spatial controller's URDF).
        for (name, data) in def.resources() {
            let f = dir.join(name);
            if std::fs::read(&f).ok().as_deref() != Some(data.as_slice()) {
                std::fs::write(&f, data).expect("the host's resource file");
            }
        }
        let callbacks = Box::new(fmi2CallbackFunctions {
            logger: logger(),
            allocateMemory: Some(calloc),
            freeMemory: Some(free),
            stepFinished: None,
            componentEnvironment: std::ptr::null_mut(),
        });
        let guid = CString::new(guid).expect("a GUID without NUL");
        let name = CString::new(name).expect("a name without NUL");
        let resources =
            CString::new(format!("file://{}", dir.display())).expect("a path without NUL");
        // SAFETY: NUL-terminated strings and a valid callback struct, live
        // during the call (the FMU copies what it keeps).
        let c = unsafe {
            fmi2Instantiate(
                name.as_ptr(),
                fmi2CoSimulation,
                guid.as_ptr(),
                resources.as_ptr(),
                &*callbacks,
                fmi2False,
                fmi2False,
            )
        };
        assert!(!c.is_null(), "fmi2Instantiate: {}", last_message());
        let mut me = Component {
            c,
            _callbacks: callbacks,
            time: 0.0,
            stop,
        };
        me.initialize();
        me
    }

    fn initialize(&mut self) {
        // SAFETY: a live instance.
        unsafe {
            check(
                "fmi2SetupExperiment",
                fmi2SetupExperiment(self.c, fmi2False, 0.0, 0.0, fmi2True, self.stop),
            );
            check(
                "fmi2EnterInitializationMode",
                fmi2EnterInitializationMode(self.c),
            );
            check(
                "fmi2ExitInitializationMode",
                fmi2ExitInitializationMode(self.c),
            );
        }
        self.time = 0.0;
    }

    /// `fmi2Reset` and initialize again: back to time 0.
    pub fn reset(&mut self) {
        // SAFETY: a live instance.
        check("fmi2Reset", unsafe { fmi2Reset(self.c) });
        self.initialize();
    }

    /// The instance, for calls of the FMI functions themselves.
    pub fn raw(&self) -> fmi2Component {
        self.c
    }

    /// The host's time (s).
    pub fn time(&self) -> f64 {
        self.time
    }

    /// `fmi2SetReal`.
    pub fn set_real(&mut self, vr: &[fmi2ValueReference], x: &[f64]) {
        assert_eq!(vr.len(), x.len());
        // SAFETY: a live instance; arrays of `len` elements.
        check("fmi2SetReal", unsafe {
            fmi2SetReal(self.c, vr.as_ptr(), vr.len(), x.as_ptr())
        });
    }

    /// `fmi2GetReal`.
    pub fn get_real(&mut self, vr: &[fmi2ValueReference], x: &mut [f64]) {
        assert_eq!(vr.len(), x.len());
        // SAFETY: a live instance; arrays of `len` elements.
        check("fmi2GetReal", unsafe {
            fmi2GetReal(self.c, vr.as_ptr(), vr.len(), x.as_mut_ptr())
        });
    }

    /// `fmi2DoStep(c, t, h, fmi2True)`.
    pub fn do_step(&mut self, h: f64) {
        // SAFETY: a live instance.
        check("fmi2DoStep", unsafe {
            fmi2DoStep(self.c, self.time, h, fmi2True)
        });
        self.time += h;
    }
}

impl Drop for Component {
    fn drop(&mut self) {
        // SAFETY: a live instance, freed once.
        unsafe {
            fmi2Terminate(self.c);
            fmi2FreeInstance(self.c);
        }
    }
}

/// A controller and a plant wired by name, stepped side by side as a
/// co-simulation master does: exchange the outputs at `t_k`, then step both.
pub struct Loop {
    /// The controller instance.
    pub controller: Component,
    /// The plant instance.
    pub plant: Component,
    state_in: Vec<fmi2ValueReference>,
    state_out: Vec<fmi2ValueReference>,
    tau_in: Vec<fmi2ValueReference>,
    tau_out: Vec<fmi2ValueReference>,
    state: Vec<f64>,
    tau: Vec<f64>,
}

/// `(input of to, output of from)` value references of equal names.
pub fn wire(
    from: &dyn ModelDefinition,
    to: &dyn ModelDefinition,
) -> (Vec<fmi2ValueReference>, Vec<fmi2ValueReference>) {
    use urvm::fmi::variables::Causality;
    to.variables()
        .variables()
        .iter()
        .filter(|v| v.causality == Causality::Input)
        .filter_map(|v| {
            from.variables()
                .by_name(&v.name)
                .filter(|o| o.causality == Causality::Output)
                .map(|o| (v.vr, o.vr))
        })
        .unzip()
}

impl Loop {
    /// The controller `c` and plant `p` of the same arm.
    pub fn new(c: &dyn ModelDefinition, p: &dyn ModelDefinition, stop: f64) -> Loop {
        let (state_in, state_out) = wire(p, c);
        let (tau_in, tau_out) = wire(c, p);
        assert!(!state_in.is_empty() && !tau_in.is_empty());
        Loop {
            controller: Component::new(c, "controller", stop),
            plant: Component::new(p, "plant", stop),
            state: vec![0.0; state_in.len()],
            tau: vec![0.0; tau_in.len()],
            state_in,
            state_out,
            tau_in,
            tau_out,
        }
    }

    /// One communication step of `h`.
    pub fn step(&mut self, h: f64) {
        self.plant.get_real(&self.state_out, &mut self.state);
        self.controller.get_real(&self.tau_out, &mut self.tau);
        self.controller.set_real(&self.state_in, &self.state);
        self.plant.set_real(&self.tau_in, &self.tau);
        self.controller.do_step(h);
        self.plant.do_step(h);
    }

    /// Reset both.
    pub fn reset(&mut self) {
        self.controller.reset();
        self.plant.reset();
    }

    /// The plant's state at the last exchange (as the controller measured it).
    pub fn measured(&self) -> &[f64] {
        &self.state
    }

    /// The controller's inputs of the measured state (value references, in
    /// the order of [`Loop::measured`]).
    pub fn state_inputs(&self) -> &[fmi2ValueReference] {
        &self.state_in
    }
}
