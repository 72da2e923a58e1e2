//! The torque-level spatial controller's definition: the structure's checks,
//! the committed modelDescription.xml of the reference robot against the
//! table, and the model's ticks equal to the `SpatialController`'s.

use super::*;
use crate::fmi::model_description;
use crate::spatial::SpatialTaskSample;

fn robots() -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("robots")
}

fn reference() -> SpatialTorqueControllerDefinition {
    let r = robots();
    SpatialTorqueControllerDefinition::from_paths(
        &r.join("bluerov2_heavy_alpha5.urdf"),
        &r.join("bluerov2_heavy_alpha5.hydro.xml"),
        "tool",
        None,
        VehicleDofs::all(),
        SpatialTask::Position,
    )
    .unwrap()
}

/// The committed description of the reference robot's torque-level
/// controller is the table's (`UPDATE_MODEL_DESCRIPTION=1` rewrites it).
#[test]
fn the_committed_model_description_is_the_tables() {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/src/fmus/spatial_torque_controller/modelDescription.xml"
    );
    let text = model_description(&reference());
    if std::env::var_os("UPDATE_MODEL_DESCRIPTION").is_some() {
        std::fs::write(path, &text).unwrap();
    }
    let committed = std::fs::read_to_string(path).unwrap_or_default();
    assert!(
        committed == text,
        "{path} is stale: rerun with UPDATE_MODEL_DESCRIPTION=1 cargo test --lib spatial_torque_controller"
    );
}

#[test]
fn the_structure_is_checked() {
    let r = robots();
    let urdf = std::fs::read_to_string(r.join("bluerov2_heavy_alpha5.urdf")).unwrap();
    let hydro = std::fs::read_to_string(r.join("bluerov2_heavy_alpha5.hydro.xml")).unwrap();
    let files = || {
        (
            ("robot.urdf".to_string(), urdf.clone()),
            ("robot.hydro.xml".to_string(), hydro.clone()),
        )
    };
    let s = structure_for(
        ("robot.urdf", &urdf),
        ("robot.hydro.xml", &hydro),
        "tool",
        None,
        VehicleDofs::all(),
        SpatialTask::Pose,
    );
    let (u, h) = files();
    let d = SpatialTorqueControllerDefinition::from_files(&s, u, h).unwrap();
    assert_eq!(d.model().task_rows(), 6);
    assert_eq!(d.layout().n_thrusters, 8);
    assert!(d.variables().by_name("cmd.wz").is_some());
    let err = |s: &Structure, u: (String, String), h: (String, String)| {
        SpatialTorqueControllerDefinition::from_files(s, u, h).unwrap_err()
    };
    let (u, h) = files();
    let changed = (h.0.clone(), h.1.replace("<", " <"));
    assert!(err(&s, u, changed).contains("`hydro` file is not the one"));
    let extra = Structure::parse(&format!("{}\ncolour = red", s.to_text())).unwrap();
    let (u, h) = files();
    assert!(err(&extra, u, h).contains("unknown structure key `colour`"));
    let (u, h) = files();
    let other = Structure::new("urvm_spatial_plant", &[]);
    assert!(err(&other, u, h).contains("is of model"));
    // Without a parameter file in the resources, nothing to allocate to.
    let no_hydro = Structure::new(MODEL_IDENTIFIER, &[("urdf", "robot.urdf".into())]);
    assert!(SpatialTorqueControllerDefinition::new(&no_hydro).is_err());
}

/// The model's ticks are the `SpatialController`'s on the same inputs, its
/// outputs the command's, and a saved state continues bit for bit.
#[test]
fn the_models_ticks_are_the_controllers() {
    let def = reference();
    let l = def.layout().clone();
    let mut values = def.variables().start_values();
    values.set(l.cmd, values.get(l.cmd) + 0.1);
    values.set(l.v, 0.05);
    let mut m = def.initialize(&values).unwrap();
    let mut c = model::controller(def.model(), def.hydro(), &l, &values).unwrap();
    let cmd = SpatialTaskSample::position(values.block(l.cmd), values.block(l.cmd + 3));
    let eta: [f64; 7] = values.block(l.x);
    let pose = crate::spatial::VehiclePose::from_eta(&eta).unwrap();
    let q = values.slice(l.x + 7, 4).to_vec();
    let v = values.slice(l.v, 10).to_vec();
    let mut out = values.clone();
    let mut saved = Vec::new();
    let mut t = 0.0;
    for k in 0..4 {
        let target = k as f64 * 0.01 + 0.01;
        m.do_step(&values, target).unwrap();
        m.write_outputs(&mut out).unwrap();
        // The model's period is the communication step as the points give it.
        let want = c
            .tick(t, target - t, &pose, &q, &v, |_| cmd)
            .unwrap()
            .clone();
        t = target;
        assert_eq!(out.slice(l.outputs, 8), want.thrust());
        assert_eq!(out.slice(l.outputs + 8, 4), &want.joint_torque[..]);
        if k == 1 {
            m.save_state(&mut saved);
        }
    }
    let mut again = def.initialize(&values).unwrap();
    again.restore_state(&saved).unwrap();
    let mut out2 = values.clone();
    again.write_outputs(&mut out2).unwrap();
    let mut m2 = def.initialize(&values).unwrap();
    m2.do_step(&values, 0.01).unwrap();
    m2.do_step(&values, 0.02).unwrap();
    let mut out3 = values.clone();
    m2.write_outputs(&mut out3).unwrap();
    assert_eq!(out2.as_slice(), out3.as_slice());
    assert!(again.restore_state(&saved[..saved.len() - 1]).is_err());
}
