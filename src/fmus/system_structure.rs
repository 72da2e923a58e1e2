//! The system structure files that wire the controller FMU to the plant FMU
//! (Fig. 3 as a co-simulation): SSP 1.0 `SystemStructure.ssd` (packed with
//! the two FMUs as `urvm_loop.ssp`) and libcosim's `OspSystemStructure.xml`
//! (OSP-IS 0.1, in a folder beside copies of the two FMUs).
//!
//! Both are written from the components' variable tables: every input of one
//! component is connected to the output of the other that carries the same
//! name (the controller's inputs `vehicle.x`, ..., `arm.dq[i]` are the
//! plant's outputs; the plant's inputs `tau_x`, ..., `tau[i]` are the
//! controller's outputs), and every parameter gets its start value as the
//! initial value of the case study.
//!
//! * SSP: `SystemStructure.ssd` at the root of the archive, the FMUs in
//!   `resources/` (`source="resources/urvm_plant.fmu"`), one component
//!   connector per connected or observed variable (typed, with its unit),
//!   one `Connection` per wired pair, and one system-level `ParameterBinding`
//!   whose inline `ssv:ParameterSet` names each parameter hierarchically
//!   (`controller.resolver.lambda`), as the SSP names a system's parameters
//!   and as `fmpy.ssp.simulation.simulate_ssp(..., parameter_set=...)`
//!   expects them. Booleans are left out of that set (they are at their start
//!   values, and fmpy 0.3 would read the literal `false` as true). The
//!   communication step is given in the `DefaultExperiment`'s annotation
//!   (SSP 1.0 has no attribute for it).
//! * OSP: `Simulators` with `source` relative to the file and the
//!   communication step as `stepSize` and `BaseStepSize`, every parameter as
//!   an `InitialValue`, and one `VariableConnection` per wired pair (libcosim
//!   orders each pair by causality itself; we write the output first).

use std::fmt::Write as _;
use std::io::Write as _;
use std::path::{Path, PathBuf};

use crate::error::{Error, Result};
use crate::fmi::model::ModelDefinition;
use crate::fmi::variables::{Causality, UnitDef, VarType};
use crate::fmi::xml::{esc, fmt_start};

/// The FMI causality of a port, as far as the structure files care.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PortKind {
    /// A parameter: gets an initial value.
    Parameter,
    /// An input: connected from the other component's output of that name.
    Input,
    /// An output: connected to the other component's input of that name, or
    /// exposed for observation.
    Output,
}

/// The FMI type of a port.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PortType {
    /// `Real`.
    Real,
    /// `Integer`.
    Integer,
    /// `Boolean`.
    Boolean,
    /// `String`.
    String,
}

impl PortType {
    fn name(self) -> &'static str {
        match self {
            PortType::Real => "Real",
            PortType::Integer => "Integer",
            PortType::Boolean => "Boolean",
            PortType::String => "String",
        }
    }
}

/// One variable of a component, as the structure files see it.
#[derive(Debug, Clone, PartialEq)]
pub struct Port {
    /// The variable's name in modelDescription.xml.
    pub name: String,
    /// Parameter, input or output.
    pub kind: PortKind,
    /// Its type.
    pub ty: PortType,
    /// Its unit (Real only).
    pub unit: Option<String>,
    /// The start value as written in modelDescription.xml (`true`/`false`
    /// for Booleans), for parameters.
    pub start: Option<String>,
}

/// One FMU of the system.
#[derive(Debug, Clone, PartialEq)]
pub struct Component {
    /// Instance name in the system (`controller`, `plant`).
    pub name: String,
    /// The FMU's file name (`urvm_controller.fmu`).
    pub fmu: String,
    /// Its variables.
    pub ports: Vec<Port>,
}

impl Component {
    /// The component `name` of the FMU file `fmu` of the model `def` (its
    /// variable table and start values).
    pub fn of(name: &str, fmu: &str, def: &dyn ModelDefinition) -> Component {
        let ports = def
            .variables()
            .variables()
            .iter()
            .map(|v| Port {
                name: v.name.clone(),
                kind: match v.causality {
                    Causality::Parameter => PortKind::Parameter,
                    Causality::Input => PortKind::Input,
                    Causality::Output => PortKind::Output,
                },
                ty: match v.ty {
                    VarType::Real => PortType::Real,
                    VarType::Integer => PortType::Integer,
                    VarType::Boolean => PortType::Boolean,
                    VarType::String => PortType::String,
                },
                unit: v.unit.map(str::to_string),
                start: v.start.map(|s| fmt_start(v, s)),
            })
            .collect();
        Component {
            name: name.into(),
            fmu: fmu.into(),
            ports,
        }
    }

    /// The component with the start value of its parameter `name` replaced
    /// by `start` (as modelDescription.xml would write it: a String
    /// parameter's text), e.g. the spatial plant's `joint_mode = velocity`
    /// in the composition with the kinematic controller. Refuses a name that
    /// is not one of its parameters.
    pub fn with_start(mut self, name: &str, start: &str) -> Result<Component> {
        let port = self
            .ports
            .iter_mut()
            .find(|p| p.kind == PortKind::Parameter && p.name == name)
            .ok_or_else(|| {
                Error::invalid(
                    "system structure",
                    format!("{} has no parameter `{name}`", self.name),
                )
            })?;
        port.start = Some(start.to_string());
        Ok(self)
    }
}

/// A connection `from.output -> to.input`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Connection {
    /// Component whose output it is.
    pub from: String,
    /// Component whose input it is.
    pub to: String,
    /// The variable's name, the same on both sides.
    pub name: String,
}

/// Every input of every component wired to the output of the same name (and
/// type) of another component; inputs that no other component provides (the
/// pilot's command, the current) are left unconnected, at their start
/// values. An input that two components provide is an error: a host that
/// connects by name could not tell which.
pub fn connections(components: &[Component]) -> Result<Vec<Connection>> {
    let mut out = Vec::new();
    for to in components {
        for p in to.ports.iter().filter(|p| p.kind == PortKind::Input) {
            let mut from = components.iter().filter(|c| {
                c.name != to.name
                    && c.ports
                        .iter()
                        .any(|q| q.kind == PortKind::Output && q.name == p.name && q.ty == p.ty)
            });
            match (from.next(), from.next()) {
                (Some(f), None) => out.push(Connection {
                    from: f.name.clone(),
                    to: to.name.clone(),
                    name: p.name.clone(),
                }),
                (None, _) => {}
                (Some(_), Some(_)) => {
                    return Err(Error::invalid(
                        "system structure",
                        format!("two components have an output for {}.{}", to.name, p.name),
                    ))
                }
            }
        }
    }
    Ok(out)
}

/// The XML declaration and the generated-file comment.
fn prologue() -> String {
    concat!(
        r#"<?xml version="1.0" encoding="UTF-8"?>"#,
        "\n<!-- Generated by `urvm fmu` from the FMUs' variable tables: do not edit. -->\n"
    )
    .to_string()
}

/// The experiment the files describe.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Experiment {
    /// Start time (s).
    pub start: f64,
    /// Stop time (s).
    pub stop: f64,
    /// Communication step (s): one controller tick per step.
    pub step: f64,
}

/// The description of the planar loop's system (Fig. 3 with Eq. 21).
pub const PLANAR_LOOP: &str = "Fig. 3 as a co-simulation: the URVM controller (resolver and computed torque, one tick per communication step) and the URVM plant (Eq. 21), wired by variable name";

/// The text of `SystemStructure.ssd` (SSP 1.0) for `components` in a system
/// named `name` described by `description`; the FMUs are referenced as
/// `resources/<fmu>`. Connectors are declared for the wired inputs and
/// outputs and for the outputs listed in `observed` (`component.variable`),
/// so that a master records them.
pub fn ssd(
    name: &str,
    description: &str,
    components: &[Component],
    observed: &[&str],
    units: &[UnitDef],
    exp: &Experiment,
) -> Result<String> {
    let conns = connections(components)?;
    let mut x = prologue();
    let w = &mut x;
    let _ = writeln!(
        w,
        r#"<ssd:SystemStructureDescription version="1.0" name="{n}" generationTool="urvm {v}"
    xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon"
    xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription"
    xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues">
  <ssd:System name="{n}" description="{d}">"#,
        n = esc(name),
        v = env!("CARGO_PKG_VERSION"),
        d = esc(description),
    );
    // System-level parameter set with hierarchical names.
    let _ = writeln!(
        w,
        r#"    <ssd:ParameterBindings>
      <ssd:ParameterBinding>
        <ssd:ParameterValues>
          <ssv:ParameterSet version="1.0" name="case_study">
            <ssv:Parameters>"#
    );
    for c in components {
        for p in c.ports.iter().filter(|p| p.kind == PortKind::Parameter) {
            let (Some(start), true) = (&p.start, p.ty != PortType::Boolean) else {
                continue;
            };
            let unit = match (&p.unit, p.ty) {
                (Some(u), PortType::Real) => format!(r#" unit="{}""#, esc(u)),
                _ => String::new(),
            };
            let _ = writeln!(
                w,
                r#"              <ssv:Parameter name="{}.{}"><ssv:{} value="{}"{unit}/></ssv:Parameter>"#,
                esc(&c.name),
                esc(&p.name),
                p.ty.name(),
                esc(start)
            );
        }
    }
    let _ = writeln!(
        w,
        r#"            </ssv:Parameters>
          </ssv:ParameterSet>
        </ssd:ParameterValues>
      </ssd:ParameterBinding>
    </ssd:ParameterBindings>
    <ssd:Elements>"#
    );
    for c in components {
        let _ = writeln!(
            w,
            r#"      <ssd:Component name="{}" type="application/x-fmu-sharedlibrary" source="resources/{}">
        <ssd:Connectors>"#,
            esc(&c.name),
            esc(&c.fmu)
        );
        for p in &c.ports {
            let wired = conns.iter().any(|k| {
                k.name == p.name
                    && ((p.kind == PortKind::Input && k.to == c.name)
                        || (p.kind == PortKind::Output && k.from == c.name))
            });
            let watched = p.kind == PortKind::Output
                && observed
                    .iter()
                    .any(|o| *o == format!("{}.{}", c.name, p.name));
            if !(wired || watched) {
                continue;
            }
            let kind = if p.kind == PortKind::Input {
                "input"
            } else {
                "output"
            };
            let ty = match (&p.unit, p.ty) {
                (Some(u), PortType::Real) => format!(r#"<ssc:Real unit="{}"/>"#, esc(u)),
                (_, t) => format!("<ssc:{}/>", t.name()),
            };
            let _ = writeln!(
                w,
                r#"          <ssd:Connector name="{}" kind="{kind}">{ty}</ssd:Connector>"#,
                esc(&p.name)
            );
        }
        let _ = writeln!(w, "        </ssd:Connectors>\n      </ssd:Component>");
    }
    let _ = writeln!(w, "    </ssd:Elements>\n    <ssd:Connections>");
    for k in &conns {
        let _ = writeln!(
            w,
            r#"      <ssd:Connection startElement="{}" startConnector="{n}" endElement="{}" endConnector="{n}"/>"#,
            esc(&k.from),
            esc(&k.to),
            n = esc(&k.name)
        );
    }
    let _ = writeln!(w, "    </ssd:Connections>\n  </ssd:System>");
    let mut used: Vec<&str> = components
        .iter()
        .flat_map(|c| c.ports.iter())
        .filter_map(|p| p.unit.as_deref())
        .collect();
    used.sort_unstable();
    used.dedup();
    let _ = writeln!(w, "  <ssd:Units>");
    for u in used {
        let b = units
            .iter()
            .find(|d| d.name == u)
            .map(|d| [d.kg, d.m, d.s, d.rad])
            .ok_or_else(|| {
                Error::invalid("system structure", format!("unit `{u}` has no definition"))
            })?;
        let mut attrs = String::new();
        for (n, e) in [("kg", b[0]), ("m", b[1]), ("s", b[2]), ("rad", b[3])] {
            if e != 0 {
                let _ = write!(attrs, r#" {n}="{e}""#);
            }
        }
        let _ = writeln!(
            w,
            r#"    <ssc:Unit name="{}"><ssc:BaseUnit{attrs}/></ssc:Unit>"#,
            esc(u)
        );
    }
    let _ = writeln!(w, "  </ssd:Units>");
    let _ = writeln!(
        w,
        r#"  <ssd:DefaultExperiment startTime="{:?}" stopTime="{:?}">
    <ssd:Annotations>
      <ssc:Annotation type="org.urvm.communication_step">
        <urvm:CommunicationStep xmlns:urvm="urn:urvm" value="{:?}" description="one controller tick per step (s)"/>
      </ssc:Annotation>
    </ssd:Annotations>
  </ssd:DefaultExperiment>
</ssd:SystemStructureDescription>"#,
        exp.start, exp.stop, exp.step
    );
    Ok(x)
}

/// The text of `OspSystemStructure.xml` (OSP-IS 0.1, libcosim) for
/// `components`, whose FMUs lie beside it.
pub fn osp(components: &[Component], exp: &Experiment) -> Result<String> {
    let conns = connections(components)?;
    let mut x = prologue();
    let w = &mut x;
    let _ = writeln!(
        w,
        r#"<OspSystemStructure xmlns="http://opensimulationplatform.com/MSMI/OSPSystemStructure" version="0.1">
  <StartTime>{:?}</StartTime>
  <EndTime>{:?}</EndTime>
  <BaseStepSize>{:?}</BaseStepSize>
  <Algorithm>fixedStep</Algorithm>
  <Simulators>"#,
        exp.start, exp.stop, exp.step
    );
    for c in components {
        let _ = writeln!(
            w,
            r#"    <Simulator name="{}" source="{}" stepSize="{:?}">
      <InitialValues>"#,
            esc(&c.name),
            esc(&c.fmu),
            exp.step
        );
        for p in c.ports.iter().filter(|p| p.kind == PortKind::Parameter) {
            if let Some(s) = &p.start {
                let _ = writeln!(
                    w,
                    r#"        <InitialValue variable="{}"><{} value="{}"/></InitialValue>"#,
                    esc(&p.name),
                    p.ty.name(),
                    esc(s)
                );
            }
        }
        let _ = writeln!(w, "      </InitialValues>\n    </Simulator>");
    }
    let _ = writeln!(w, "  </Simulators>\n  <Connections>");
    for k in &conns {
        let _ = writeln!(
            w,
            r#"    <VariableConnection>
      <Variable simulator="{}" name="{n}"/>
      <Variable simulator="{}" name="{n}"/>
    </VariableConnection>"#,
            esc(&k.from),
            esc(&k.to),
            n = esc(&k.name)
        );
    }
    let _ = writeln!(w, "  </Connections>\n</OspSystemStructure>");
    Ok(x)
}

/// The OSP system structure's file name (libcosim's convention).
pub const OSP_FILE: &str = "OspSystemStructure.xml";

fn io(what: &str, e: impl std::fmt::Display) -> Error {
    Error::invalid("system structure", format!("{what}: {e}"))
}

/// Pack `ssd` and the FMUs `fmus` (paths; stored as `resources/<file name>`)
/// into the SSP archive `out`.
pub fn pack_ssp(out: &Path, ssd: &str, fmus: &[&Path]) -> Result<()> {
    use zip::write::SimpleFileOptions;
    use zip::CompressionMethod;
    let file =
        std::fs::File::create(out).map_err(|e| io(&format!("creating {}", out.display()), e))?;
    let mut z = zip::ZipWriter::new(file);
    let deflated = SimpleFileOptions::default()
        .compression_method(CompressionMethod::Deflated)
        .unix_permissions(0o644);
    // An FMU is a zip already: store it as is.
    let stored = deflated.compression_method(CompressionMethod::Stored);
    let zerr = |e: zip::result::ZipError| io("writing the SSP", e);
    z.start_file("SystemStructure.ssd", deflated)
        .map_err(zerr)?;
    z.write_all(ssd.as_bytes())
        .map_err(|e| io("writing the SSP", e))?;
    z.add_directory("resources/", deflated).map_err(zerr)?;
    for f in fmus {
        let name = f
            .file_name()
            .and_then(|n| n.to_str())
            .ok_or_else(|| io("FMU path", f.display()))?;
        let data = std::fs::read(f).map_err(|e| io(&format!("reading {}", f.display()), e))?;
        z.start_file(format!("resources/{name}"), stored)
            .map_err(zerr)?;
        z.write_all(&data).map_err(|e| io("writing the SSP", e))?;
    }
    z.finish().map_err(zerr)?;
    Ok(())
}

/// Write the system `name` of `components` (their FMUs `fmus`, in the
/// components' order) into `dir`: `name.ssp` (the SSD and the FMUs) and
/// `name_osp/` (the FMUs' copies beside [`OSP_FILE`]), the units' definitions
/// from `units`. Returns the files written.
pub fn write_system(
    dir: &Path,
    (name, description): (&str, &str),
    components: &[Component],
    fmus: &[&Path],
    observed: &[&str],
    units: &[UnitDef],
    exp: &Experiment,
) -> Result<Vec<PathBuf>> {
    let mut files = Vec::new();
    let ssp = dir.join(format!("{name}.ssp"));
    let text = ssd(name, description, components, observed, units, exp)?;
    pack_ssp(&ssp, &text, fmus)?;
    files.push(ssp);
    let od = dir.join(format!("{name}_osp"));
    std::fs::create_dir_all(&od).map_err(|e| io(&format!("creating {}", od.display()), e))?;
    for f in fmus {
        let to = od.join(f.file_name().ok_or_else(|| io("FMU path", f.display()))?);
        std::fs::copy(f, &to).map_err(|e| io(&format!("copying {}", f.display()), e))?;
        files.push(to);
    }
    let ox = od.join(OSP_FILE);
    std::fs::write(&ox, osp(components, exp)?)
        .map_err(|e| io(&format!("writing {}", ox.display()), e))?;
    files.push(ox);
    Ok(files)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn port(name: &str, kind: PortKind) -> Port {
        Port {
            name: name.into(),
            kind,
            ty: PortType::Real,
            unit: Some("m".into()),
            start: (kind == PortKind::Parameter).then(|| "1.5".into()),
        }
    }

    fn pair() -> Vec<Component> {
        vec![
            Component {
                name: "controller".into(),
                fmu: "c.fmu".into(),
                ports: vec![
                    port("vehicle.x", PortKind::Input),
                    port("tau_x", PortKind::Output),
                    port("gain", PortKind::Parameter),
                ],
            },
            Component {
                name: "plant".into(),
                fmu: "p.fmu".into(),
                ports: vec![
                    port("tau_x", PortKind::Input),
                    port("vehicle.x", PortKind::Output),
                    port("ee.x", PortKind::Output),
                ],
            },
        ]
    }

    #[test]
    fn inputs_are_wired_to_the_outputs_of_the_same_name() {
        let c = connections(&pair()).unwrap();
        assert_eq!(
            c,
            vec![
                Connection {
                    from: "plant".into(),
                    to: "controller".into(),
                    name: "vehicle.x".into()
                },
                Connection {
                    from: "controller".into(),
                    to: "plant".into(),
                    name: "tau_x".into()
                },
            ]
        );
        let mut unwired = pair();
        unwired[1].ports.retain(|p| p.name != "vehicle.x");
        assert_eq!(connections(&unwired).unwrap().len(), 1);
        let mut twice = pair();
        twice.push(Component {
            name: "other".into(),
            ..twice[1].clone()
        });
        let e = connections(&twice).unwrap_err().to_string();
        assert!(
            e.contains("two components have an output for controller.vehicle.x"),
            "{e}"
        );
    }
}
