//! The spatial case study: a BlueROV2 Heavy carrying a
//! Reach Alpha 5 whose jaws follow a 3-D cubic path that ends beyond the
//! arm's reach, so that the vehicle must move; every scheme through the one
//! generic resolver ([`Resolver<SpatialModel>`]) and the generic integrator
//! ([`Stepper`]).
//!
//! # The system
//! `robots/bluerov2_heavy_alpha5.urdf` ([`REFERENCE_URDF`]), tool frame `tool`
//! (the jaws' grip point). The mount pose is the URDF's (its header says
//! why): the arm's base 0.19 m ahead of and 0.12 m below the vehicle origin,
//! pitched by +90 deg so that the arm reaches forward, under the camera, with
//! its elbow working in the vehicle's vertical x-z plane. All six body
//! velocities are commanded (the Heavy is fully actuated), a position task
//! (`m = 3`, `n = 6 + 4 = 10`).
//!
//! # The run ([`SpatialCaseStudy::reference`])
//! * Vehicle at `(0, 0, 5)` m in `{n}` (5 m deep), level, heading north; arm
//!   at `q0 = (3.15, 1.2, 1.2, 3.1)` rad (roll and wrist mid-range, shoulder
//!   and elbow bent: `rho = 4.98e-3 m^3`, 70 % of the arm's best, the jaws
//!   0.39 m ahead of and 0.31 m below the vehicle origin).
//! * The path from the jaws' start `p0`, in `{n}`, zero-velocity cubic
//!   segments ([`crate::trajectory::CubicPath`]): to `p0 + (-0.08, 0.10,
//!   -0.06)` m in 5 s and to `p0 + (0.04, -0.10, 0.04)` m in 5 s, both within
//!   the arm's reach from the start pose (`tests/spatial_case_study.rs` solves
//!   the arm's inverse kinematics along them, within the joint ranges, and
//!   the arm alone needs at most about 0.42 rad/s there), then to
//!   `p0 + (1.2, 0.3, 0.4)` m in 15 s, 1.3 m away where the 0.38 m arm cannot
//!   follow without the vehicle, then 5 s of holding: 30 s.
//! * Classical RK4 at 10 ms (the resolver's rates at the stage times with the
//!   reference sampled there, [`Stepper`]); the quaternion is renormalised
//!   after every stage.
//!
//! # Resolver parameters ([`spatial_params`])
//! The paper's Sec. 4 values carried over to the spatial system:
//! `W^-1 = 0.1` for the vehicle's linear and `1e-8` for its angular
//! velocities (the vehicle keeps its attitude, as the paper's keeps its yaw),
//! 1 for the joints; `K_p = 10` per task row; `K_s = 10` for the linear and
//! 100 for the angular velocities; the station the previous pose (Sec. 4).
//! The paper's `rho_bar = 1.3`, `lambda = 10` and switch width `0.05` are
//! for its planar arm of three 1 m links, whose best `rho` is 2.63 m^2 (so
//! `rho_bar` is about half the arm's best); `rho` of another arm has other
//! units and scale, so the three are rescaled by `s = rho_best / 2.63`,
//! `rho_best` the arm's best `rho` ([`arm_best_rho`]): `rho_bar = 1.3 s`,
//! `lambda = 10 / s` (so that the escape velocity `lambda W^-1 grad rho`
//! keeps its size) and the width `0.05 s`. For the Alpha 5 `rho_best =
//! 7.05e-3 m^3`, `rho_bar = 3.47e-3 m^3`.
//!
//! # What the schemes do (`urvm compare --robot robots/bluerov2_heavy_alpha5.urdf --tip tool`)
//! `dexterous-strict` holds the vehicle exactly (to rounding) while the
//! target is within reach, the arm alone following the path; once the target
//! leaves the reach and `rho` falls below `rho_bar`, the escape moves the
//! vehicle (1.18 m by the end) and the jaws stay on the path (error below
//! 1e-9 m). `min-norm`, `robust-task-priority` and `dexterous` (Eq. 19 as
//! printed) move the vehicle about 0.11 m already while the arm could do the
//! job. `task-priority` (Eq. 10) holds the vehicle too, but drives the arm
//! into its singularity (`rho` to 1e-8) and leans on the joint speed limits
//! from then on; `projected-gradient` climbs to the arm's best `rho` at once,
//! moving the vehicle most. `tests/spatial_case_study.rs` holds these
//! statements.
//!
//! # Figures ([`SpatialSummary`])
//! From the recorded states, with the kinematics and `rho` evaluated again
//! from them: the vehicle's displacement while the target is within reach,
//! the smallest and final `rho`, the end-effector error (largest and final),
//! the largest change of `zeta` between steps, and the limit activity: the
//! limit stage's smallest task scale and the steps in which it saturated
//! (from the resolver's diagnostics), and, independently of it, the steps in
//! which the commanded rate left the box of
//! [`crate::task_model::TaskModel::velocity_bounds`] and the largest joint
//! speed over its limit and position beyond its range.

use crate::control_loop::{run_steps, Integrator, Stepper};
use crate::csv::RunTable;
use crate::error::{Error, Result};
use crate::resolver::{Resolver, ResolverParams, Scheme, StationReference};
use crate::spatial::model::SpatialModel;
use crate::spatial::pose::VehiclePose;
use crate::spatial::task_model::{configuration, SpatialTaskKinematics, POSE_COORDS};
use crate::spatial::trajectory::SpatialTrajectory;
use crate::spatial::urdf::ArmSpec;
use crate::task_model::TaskModel;

/// The reference system's URDF (`robots/bluerov2_heavy_alpha5.urdf`).
pub const REFERENCE_URDF: &str = include_str!("../../robots/bluerov2_heavy_alpha5.urdf");

/// Settings of a spatial case-study run.
#[derive(Debug, Clone, PartialEq)]
pub struct SpatialCaseStudy {
    /// The system (its DOF selection and task included).
    pub model: SpatialModel,
    /// Scheme.
    pub scheme: Scheme,
    /// Step (s).
    pub dt: f64,
    /// Integrator.
    pub integrator: Integrator,
    /// The vehicle's start pose.
    pub start: VehiclePose,
    /// The arm's start joint positions.
    pub q0: Vec<f64>,
    /// The path's waypoints after the start, relative to the tool's start
    /// position, in `{n}` (m).
    pub offsets: Vec<[f64; 3]>,
    /// Duration of each segment (s).
    pub durations: Vec<f64>,
    /// How many of the first segments stay within the arm's reach from the
    /// start pose.
    pub in_reach: usize,
    /// Holding time after the last waypoint (s).
    pub hold: f64,
}

impl SpatialCaseStudy {
    /// The case study of the module docs on the reference system.
    pub fn reference() -> Result<Self> {
        let model = SpatialModel::from_urdf_str(REFERENCE_URDF, &ArmSpec::new("tool"))?;
        let mut cs = SpatialCaseStudy::for_model(model);
        cs.q0 = vec![3.15, 1.2, 1.2, 3.1];
        Ok(cs)
    }

    /// The same run for any system: the arm where [`arm_best_rho`] found its
    /// best `rho` (mid-range is often a stretched, singular arm), the path's
    /// offsets those of the reference system scaled by the arm's reach
    /// ([`arm_reach`]; 0.38 m for the Alpha 5), so that the last waypoint is
    /// about 3.4 reaches away. Whether the first two segments are within the
    /// reach of that arm is not checked.
    pub fn for_model(model: SpatialModel) -> Self {
        let s = arm_reach(&model) / ALPHA5_REACH;
        let offsets = [[-0.08, 0.10, -0.06], [0.04, -0.10, 0.04], [1.2, 0.3, 0.4]]
            .map(|p| p.map(|v| v * s))
            .to_vec();
        SpatialCaseStudy {
            q0: arm_best_rho(&model, BEST_RHO_SAMPLES).1,
            model,
            scheme: crate::resolver::Scheme::DEFAULT,
            dt: 0.01,
            integrator: Integrator::Rk4,
            start: VehiclePose::new(
                nalgebra::Vector3::new(0.0, 0.0, 5.0),
                nalgebra::UnitQuaternion::identity(),
            ),
            offsets,
            durations: vec![5.0, 5.0, 15.0],
            in_reach: 2,
            hold: 5.0,
        }
    }

    /// The start configuration `x0 = [eta; q0]`.
    pub fn x0(&self) -> Vec<f64> {
        configuration(&self.start, &self.q0)
    }

    /// Time simulated: the path and the hold (s).
    pub fn run_time(&self) -> f64 {
        self.durations.iter().sum::<f64>() + self.hold
    }

    /// When the target leaves the arm's reach: the end of the in-reach
    /// segments (s).
    pub fn in_reach_time(&self) -> f64 {
        self.durations[..self.in_reach.min(self.durations.len())]
            .iter()
            .sum()
    }

    /// Check the settings.
    pub fn validate(&self) -> Result<()> {
        self.model.check_state(&self.x0())?;
        let pos = |name: &'static str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(Error::invalid(
                    name,
                    format!("must be finite and > 0, got {v}"),
                ))
            }
        };
        pos("dt", self.dt)?;
        if !(self.hold.is_finite() && self.hold >= 0.0) {
            return Err(Error::invalid("hold", "must be finite and >= 0"));
        }
        if self.dt > self.run_time() {
            return Err(Error::invalid("dt", "longer than the run"));
        }
        if self.in_reach > self.durations.len() {
            return Err(Error::invalid("in_reach", "more than the segments"));
        }
        Ok(())
    }

    /// The tool's path: from its start position through the offsets.
    pub fn trajectory(&self) -> Result<SpatialTrajectory> {
        let m = &self.model;
        let mut kin = m.kinematics();
        m.update(&mut kin, &self.x0());
        let p0 = kin.kinematics().tool_position();
        let mut w = vec![[p0.x, p0.y, p0.z]];
        for o in &self.offsets {
            w.push([p0.x + o[0], p0.y + o[1], p0.z + o[2]]);
        }
        SpatialTrajectory::new(&w, &self.durations)
    }

    /// The tool's attitude at the start (`[w, i, j, k]`), the attitude
    /// reference of a pose task.
    pub fn start_attitude(&self) -> [f64; 4] {
        let m = &self.model;
        let mut kin = m.kinematics();
        m.update(&mut kin, &self.x0());
        let mut ee = [0.0; crate::task_model::END_EFFECTOR_LEN];
        m.end_effector(&kin, &mut ee);
        [ee[3], ee[4], ee[5], ee[6]]
    }

    /// The resolver of this run ([`spatial_params`]).
    pub fn resolver(&self) -> Result<Resolver<SpatialModel>> {
        let params = spatial_params(&self.model, self.scheme, self.dt);
        Resolver::new(self.model.clone(), params)
    }

    /// Run the kinematic loop and record it.
    pub fn run(&self) -> Result<SpatialRun> {
        self.validate()?;
        let traj = self.trajectory()?;
        let mut resolver = self.resolver()?;
        let m = &self.model;
        let n = TaskModel::n_dof(m);
        let x0 = self.x0();
        let mut st = Stepper::new(self.integrator, self.dt, &x0, n);
        // A pose task holds the tool's start attitude (a position task
        // ignores it).
        let attitude = self.start_attitude();
        let steps = run_steps(self.run_time(), self.dt)? as usize;
        let mut run = SpatialRun::new(self, steps + 1);
        let (mut lo, mut hi) = (vec![0.0; n], vec![0.0; n]);
        for _ in 0..steps {
            let info = st.advance(&mut resolver, |t| traj.sample_pose(t, attitude))?;
            let x = st.q_start();
            m.velocity_bounds(x, self.dt, &mut lo, &mut hi);
            let pd = info.reference.position;
            run.push(info.time, x, st.qdot(), &pd, &info.diagnostics, &lo, &hi);
        }
        // Final row: the rates evaluated (not integrated) at the final state.
        let (t, x) = (st.time(), st.q().to_vec());
        let r = traj.sample_pose(t, attitude);
        let mut zeta = vec![0.0; n];
        resolver.begin_step(&x, self.dt)?;
        let d = resolver.rates(&x, &r, &mut zeta)?;
        m.velocity_bounds(&x, self.dt, &mut lo, &mut hi);
        run.push(t, &x, &zeta, &r.position, &d, &lo, &hi);
        run.finish(self, resolver.params().rho_bar);
        Ok(run)
    }
}

/// The Alpha 5's reach by [`arm_reach`] (m), the scale of the path offsets.
const ALPHA5_REACH: f64 = 0.38;

/// An estimate of the arm's reach: the lengths of the links from the first
/// joint out (the joint origins' offsets and the tool's, plus the travel of
/// prismatic joints) (m).
pub fn arm_reach(model: &SpatialModel) -> f64 {
    let mut r: f64 = model
        .joints()
        .iter()
        .skip(1)
        .map(|j| j.origin.translation.norm())
        .sum();
    for j in model.joints() {
        if j.kind == crate::spatial::model::JointKind::Prismatic {
            let (lo, hi) = (j.limits.lower, j.limits.upper);
            if lo.is_finite() && hi.is_finite() {
                r += hi - lo;
            }
        }
    }
    r + model.tool().translation.norm()
}

/// The largest `rho` of the arm over `samples` seeded samples of its joint
/// ranges (continuous joints over `[-pi, pi)`), and the joint positions
/// where it was found: an estimate of the arm's best dexterity, the scale of
/// [`spatial_params`]. `rho` does not depend on the vehicle's pose.
/// Allocates (a setup helper).
pub fn arm_best_rho(model: &SpatialModel, samples: usize) -> (f64, Vec<f64>) {
    let mut kin = model.kinematics();
    let mut ws = model.mobility_workspace();
    let mut x = configuration(&VehiclePose::default(), &model.mid_range());
    // SplitMix64, seeded: the same estimate on every run.
    let mut state = 0x5EED_u64;
    let mut uniform = |lo: f64, hi: f64| {
        state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        lo + (hi - lo) * ((z >> 11) as f64 / (1u64 << 53) as f64)
    };
    let mut best = (0.0f64, model.mid_range());
    for _ in 0..samples {
        for (i, j) in model.joints().iter().enumerate() {
            let (lo, hi) = (j.limits.lower, j.limits.upper);
            let (lo, hi) = if lo.is_finite() && hi.is_finite() {
                (lo, hi)
            } else {
                (-std::f64::consts::PI, std::f64::consts::PI)
            };
            x[POSE_COORDS + i] = uniform(lo, hi);
        }
        model.update(&mut kin, &x);
        let rho = model.mobility(&kin, &mut ws, None).rho;
        if rho > best.0 {
            best = (rho, x[POSE_COORDS..].to_vec());
        }
    }
    best
}

/// Samples of [`arm_best_rho`] in the case study.
pub const BEST_RHO_SAMPLES: usize = 4096;

/// The best `rho` of the paper's planar arm (three 1 m links, m^2: the
/// largest over 10^5 random joint angles, as [`arm_best_rho`] estimates it).
const PLANAR_BEST_RHO: f64 = 2.6346;

/// The resolver parameters of the spatial case study for `model` (module
/// docs).
pub fn spatial_params(
    model: &SpatialModel,
    scheme: Scheme,
    dt: f64,
) -> ResolverParams<VehiclePose> {
    let (best, _) = arm_best_rho(model, BEST_RHO_SAMPLES);
    let s = if best > 0.0 {
        best / PLANAR_BEST_RHO
    } else {
        1.0
    };
    let mut winv = Vec::new();
    let mut ks = Vec::new();
    for d in model.dofs().iter() {
        winv.push(if d.is_angular() { 1e-8 } else { 0.1 });
        ks.push(if d.is_angular() { 0.1 / dt } else { 0.01 / dt });
    }
    winv.extend(std::iter::repeat_n(1.0, model.n_joints()));
    ResolverParams {
        scheme,
        winv,
        weighted: true,
        lambda: 10.0 / s,
        rho_bar: 1.3 * s,
        kp: vec![10.0; model.task_rows()],
        ks,
        station: StationReference::Previous,
        pinv_rtol: 1e-14,
        damping_eps: 0.1,
        damping_max: 0.1,
        switch_width: 0.05 * s,
    }
}

/// The record of a spatial run: one row per step, at the step's start.
#[derive(Debug, Clone)]
pub struct SpatialRun {
    table: RunTable,
    /// Figures of merit.
    pub summary: SpatialSummary,
    n_coords: usize,
    n_dof: usize,
    in_reach_time: f64,
    kin: SpatialTaskKinematics,
}

/// Figures of merit of a spatial run (module docs).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SpatialSummary {
    /// Simulated time (s).
    pub duration: f64,
    /// When the target leaves the arm's reach (s; a setting of the run).
    pub in_reach_time: f64,
    /// The shaping threshold `rho_bar` of the run (m^3; a setting).
    pub rho_bar: f64,
    /// Largest distance of the vehicle from its start while the target is
    /// within the arm's reach (m).
    pub vehicle_displacement_in_reach: f64,
    /// Largest attitude change of the vehicle while the target is within
    /// reach (rad).
    pub vehicle_rotation_in_reach: f64,
    /// Distance of the vehicle from its start at the end (m).
    pub final_vehicle_displacement: f64,
    /// Smallest `rho` and when (s).
    pub min_rho: f64,
    /// When `rho` was smallest (s).
    pub min_rho_time: f64,
    /// `rho` at the end.
    pub final_rho: f64,
    /// Largest `|p_d - p|` (m).
    pub max_ee_error: f64,
    /// `|p_d - p|` at the end (m).
    pub final_ee_error: f64,
    /// Pose task: the largest angle between the tool's attitude and its
    /// start attitude, the reference (rad); 0 for a position task.
    pub max_attitude_error: f64,
    /// Largest change of a component of `zeta` between consecutive steps
    /// (m/s or rad/s).
    pub max_zeta_jump: f64,
    /// Largest joint speed over its limit (`max |q_i'| / v_max,i`).
    pub max_joint_speed_ratio: f64,
    /// Largest distance of a joint beyond its range (rad or m; 0 inside).
    pub max_range_excess: f64,
    /// Steps whose commanded rate left the velocity box.
    pub box_violation_steps: f64,
    /// Largest excess of a commanded rate over its box (m/s or rad/s).
    pub max_box_excess: f64,
    /// Smallest task scale of the limit stage (1: the task was kept).
    pub min_task_scale: f64,
    /// Steps in which the limit stage saturated a coordinate.
    pub saturated_steps: f64,
    /// Largest relative residual of the task equation
    /// ([`crate::resolver::Diagnostics::task_residual`]) over the recorded
    /// steps.
    pub max_task_residual: f64,
}

impl SpatialSummary {
    /// Every figure with its field name (the rows of `urvm simulate
    /// --summary-csv` for a spatial run).
    pub fn fields(&self) -> [(&'static str, f64); 20] {
        [
            ("duration", self.duration),
            ("in_reach_time", self.in_reach_time),
            ("rho_bar", self.rho_bar),
            (
                "vehicle_displacement_in_reach",
                self.vehicle_displacement_in_reach,
            ),
            ("vehicle_rotation_in_reach", self.vehicle_rotation_in_reach),
            (
                "final_vehicle_displacement",
                self.final_vehicle_displacement,
            ),
            ("min_rho", self.min_rho),
            ("min_rho_time", self.min_rho_time),
            ("final_rho", self.final_rho),
            ("max_ee_error", self.max_ee_error),
            ("final_ee_error", self.final_ee_error),
            ("max_attitude_error", self.max_attitude_error),
            ("max_zeta_jump", self.max_zeta_jump),
            ("max_joint_speed_ratio", self.max_joint_speed_ratio),
            ("max_range_excess", self.max_range_excess),
            ("box_violation_steps", self.box_violation_steps),
            ("max_box_excess", self.max_box_excess),
            ("min_task_scale", self.min_task_scale),
            ("saturated_steps", self.saturated_steps),
            ("max_task_residual", self.max_task_residual),
        ]
    }

    /// `name,value` lines of every figure.
    pub fn to_csv(&self) -> String {
        crate::csv::fields_csv(&self.fields())
    }
}

impl std::fmt::Display for SpatialSummary {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        for (name, v) in self.fields() {
            writeln!(f, "{name:32} {v:.6e}")?;
        }
        Ok(())
    }
}

/// The markdown table of the spatial case study, one row per scheme.
pub fn spatial_table(rows: &[(Scheme, SpatialSummary)]) -> String {
    let mut s = String::from(
        "| scheme | vehicle displacement in reach (m) | final vehicle displacement (m) \
         | min rho | final rho | max ee error (m) | final ee error (m) \
         | max zeta jump | max joint speed / limit | box violations (steps) \
         | min task scale | saturated (steps) |\n\
         |---|---|---|---|---|---|---|---|---|---|---|---|\n",
    );
    for (scheme, f) in rows {
        s.push_str(&format!(
            "| {} | {:.3e} | {:.3} | {:.3e} | {:.3e} | {:.3e} | {:.3e} | {:.3e} | {:.3} | {} | {:.3} | {} |\n",
            scheme.name(),
            f.vehicle_displacement_in_reach,
            f.final_vehicle_displacement,
            f.min_rho,
            f.final_rho,
            f.max_ee_error,
            f.final_ee_error,
            f.max_zeta_jump,
            f.max_joint_speed_ratio,
            f.box_violation_steps,
            f.min_task_scale,
            f.saturated_steps,
        ));
    }
    s
}

impl SpatialRun {
    fn new(cs: &SpatialCaseStudy, rows: usize) -> Self {
        let m = &cs.model;
        let mut columns: Vec<String> = ["time", "x", "y", "z", "qw", "qx", "qy", "qz"]
            .iter()
            .map(|s| s.to_string())
            .collect();
        for j in m.joints() {
            columns.push(format!("q_{}", j.name));
        }
        for d in m.dofs().iter() {
            columns.push(format!("nu_{}", d.name()));
        }
        for j in m.joints() {
            columns.push(format!("dq_{}", j.name));
        }
        for c in [
            "xd",
            "yd",
            "zd",
            "xe",
            "ye",
            "ze",
            "ee_error",
            "rho",
            "k",
            "gamma",
            "task_scale",
            "saturated",
            "box_excess",
            "task_residual",
        ] {
            columns.push(c.to_string());
        }
        SpatialRun {
            table: RunTable::new(columns, rows),
            summary: SpatialSummary::default(),
            n_coords: TaskModel::n_coords(m),
            n_dof: TaskModel::n_dof(m),
            in_reach_time: cs.in_reach_time(),
            kin: m.kinematics(),
        }
    }

    #[allow(clippy::too_many_arguments)]
    fn push(
        &mut self,
        t: f64,
        x: &[f64],
        zeta: &[f64],
        pd: &[f64; 3],
        d: &crate::resolver::Diagnostics,
        lo: &[f64],
        hi: &[f64],
    ) {
        self.table.extend(&[t]);
        self.table.extend(x);
        self.table.extend(zeta);
        self.table.extend(pd);
        let e = &d.end_effector;
        self.table.extend(&e[..3]);
        let err = ((pd[0] - e[0]).powi(2) + (pd[1] - e[1]).powi(2) + (pd[2] - e[2]).powi(2)).sqrt();
        let excess = zeta
            .iter()
            .zip(lo.iter().zip(hi))
            .map(|(z, (l, h))| (l - z).max(z - h).max(0.0))
            .fold(0.0, f64::max);
        self.table.extend(&[
            err,
            d.rho,
            d.k,
            d.gamma,
            d.task_scale,
            d.saturated as f64,
            excess,
            d.task_residual,
        ]);
    }

    /// The figures, from the recorded states (module docs).
    fn finish(&mut self, cs: &SpatialCaseStudy, rho_bar: f64) {
        let m = &cs.model;
        let (nc, n) = (self.n_coords, self.n_dof);
        let u = m.n_vehicle();
        let ix = 1;
        let iz = ix + nc;
        let ipd = iz + n;
        let icol = |s: &Self, name: &str| s.index(name).expect("column");
        let (iscale, isat, iexcess, iresidual) = (
            icol(self, "task_scale"),
            icol(self, "saturated"),
            icol(self, "box_excess"),
            icol(self, "task_residual"),
        );
        let mut f = SpatialSummary {
            in_reach_time: self.in_reach_time,
            rho_bar,
            min_rho: f64::INFINITY,
            min_task_scale: f64::INFINITY,
            ..SpatialSummary::default()
        };
        let mut ws = m.mobility_workspace();
        let r0 = self.row(0).to_vec();
        let start = crate::spatial::task_model::pose_of(&r0[ix..ix + nc]);
        let mut kin = self.kin.clone();
        let a = cs.start_attitude();
        let attitude = nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
            a[0], a[1], a[2], a[3],
        ));
        for i in 0..self.rows() {
            let r = self.row(i).to_vec();
            let t = r[0];
            let x = &r[ix..ix + nc];
            let zeta = &r[iz..iz + n];
            m.update(&mut kin, x);
            let p = kin.kinematics().tool_position();
            let pd = &r[ipd..ipd + 3];
            let err =
                ((pd[0] - p.x).powi(2) + (pd[1] - p.y).powi(2) + (pd[2] - p.z).powi(2)).sqrt();
            f.max_ee_error = f.max_ee_error.max(err);
            f.final_ee_error = err;
            if m.task() == crate::spatial::model::SpatialTask::Pose {
                let q = nalgebra::UnitQuaternion::from_matrix(&kin.kinematics().tool_rotation());
                f.max_attitude_error = f.max_attitude_error.max(q.angle_to(&attitude));
            }
            let rho = m.mobility(&kin, &mut ws, None).rho;
            if rho < f.min_rho {
                f.min_rho = rho;
                f.min_rho_time = t;
            }
            f.final_rho = rho;
            let pose = crate::spatial::task_model::pose_of(x);
            let disp = (pose.position - start.position).norm();
            f.final_vehicle_displacement = disp;
            if t <= self.in_reach_time + 1e-9 {
                f.vehicle_displacement_in_reach = f.vehicle_displacement_in_reach.max(disp);
                f.vehicle_rotation_in_reach = f
                    .vehicle_rotation_in_reach
                    .max(pose.orientation.angle_to(&start.orientation));
            }
            for (jj, j) in m.joints().iter().enumerate() {
                let q = x[POSE_COORDS + jj];
                let l = &j.limits;
                f.max_range_excess = f.max_range_excess.max(l.lower - q).max(q - l.upper);
                f.max_joint_speed_ratio =
                    f.max_joint_speed_ratio.max(zeta[u + jj].abs() / l.velocity);
            }
            if i > 0 {
                let prev = self.row(i - 1);
                for c in 0..n {
                    f.max_zeta_jump = f.max_zeta_jump.max((zeta[c] - prev[iz + c]).abs());
                }
            }
            if r[iexcess] > 0.0 {
                f.box_violation_steps += 1.0;
            }
            f.max_box_excess = f.max_box_excess.max(r[iexcess]);
            f.min_task_scale = f.min_task_scale.min(r[iscale]);
            f.max_task_residual = f.max_task_residual.max(r[iresidual]);
            if r[isat] > 0.0 {
                f.saturated_steps += 1.0;
            }
            f.duration = t;
        }
        self.summary = f;
    }
}

impl std::ops::Deref for SpatialRun {
    type Target = RunTable;

    /// The recorded rows.
    fn deref(&self) -> &RunTable {
        &self.table
    }
}
