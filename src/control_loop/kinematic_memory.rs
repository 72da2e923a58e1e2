//! The layout of a [`super::KinematicControlLoop`]'s saved memory, for any
//! model whose station pose can be written as numbers ([`StationMemory`]):
//!
//! | entries | content |
//! |---|---|
//! | 1 | layout tag `20261222.02` |
//! | 1 | primed flag (0 or 1) |
//! | `n_coords` | the integrated reference `x_d(t_k+1)` |
//! | `n_coords` | `x_d(t_k)` of the last tick |
//! | `n_dof` | `zeta_d(t_k)` of the last tick |
//! | 1 | the last tick's `h` |
//! | 30 | the diagnostics (`rho`, `sigma_min`, `k`, `gamma`, `rho_dot`, end effector 7, `e_p` 6, `e_s` 6, conflict flag and value, damping, task scale, saturated count, task residual) |
//! | `2 + (1 + L) + (10 + L)` | the resolver's memory: previous `rho` and pose (flag + value each), the latch (flag, `gamma`, `rho_dot`, station kind, error 6, target `L`) |
//!
//! with `L` = [`StationMemory::LEN`]. Every flag is checked to be 0 or 1 and
//! every value finite before anything is applied; nothing allocates.

use super::memory::{
    invalid_memory, put_conflict_damping, put_figures, put_task_residual, read_conflict_damping,
    read_figures, read_task_residual, Reader, Writer,
};
use crate::error::Result;
use crate::resolver::{Diagnostics, ResolverMemory, StationLatch, StepLatch};
use crate::task_model::{END_EFFECTOR_LEN, MAX_TASK_ROWS, MAX_VEHICLE_DOF};

/// Layout tag of a kinematic loop's memory (first entry).
const TAG: f64 = 20_261_222.02;
/// Entries of the diagnostics.
const DIAG_LEN: usize = 5 + END_EFFECTOR_LEN + MAX_TASK_ROWS + MAX_VEHICLE_DOF + 2 + 4;

/// A station pose ([`crate::task_model::TaskModel::Station`]) as a fixed
/// number of `f64`s, restored bit for bit.
pub trait StationMemory: Copy {
    /// Number of values.
    const LEN: usize;
    /// Write the pose into `out` (`LEN` long).
    fn write_values(&self, out: &mut [f64]);
    /// The pose of `values` (`LEN` long, finite); refuse what no pose writes.
    fn read_values(values: &[f64]) -> Result<Self>;
}

impl StationMemory for [f64; 3] {
    const LEN: usize = 3;
    fn write_values(&self, out: &mut [f64]) {
        out.copy_from_slice(self);
    }
    fn read_values(values: &[f64]) -> Result<Self> {
        Ok([values[0], values[1], values[2]])
    }
}

/// The outputs of one tick (double-buffered: a failed tick changes nothing).
#[derive(Debug, Clone)]
pub(super) struct KinematicFrame {
    /// `x_d(t_k)`.
    pub(super) x: Vec<f64>,
    /// `zeta_d(t_k)`.
    pub(super) zeta: Vec<f64>,
    /// The tick's `h` (0 before the first).
    pub(super) h: f64,
    /// The resolver's diagnostics at `x_d(t_k)`.
    pub(super) diagnostics: Diagnostics,
}

impl KinematicFrame {
    pub(super) fn new(n_coords: usize, n_dof: usize) -> Self {
        KinematicFrame {
            x: vec![0.0; n_coords],
            zeta: vec![0.0; n_dof],
            h: 0.0,
            diagnostics: Diagnostics::default(),
        }
    }

    pub(super) fn clear(&mut self) {
        self.x.fill(0.0);
        self.zeta.fill(0.0);
        self.h = 0.0;
        self.diagnostics = Diagnostics::default();
    }
}

/// Entries of a memory of a loop with `n_coords`, `n_dof` and station `S`.
pub(super) fn memory_len<S: StationMemory>(n_coords: usize, n_dof: usize) -> usize {
    3 + 2 * n_coords + n_dof + DIAG_LEN + resolver_memory_len::<S>()
}

/// Write a memory (`buf` of [`memory_len`]).
pub(super) fn save<S: StationMemory>(
    buf: &mut [f64],
    primed: bool,
    state: &[f64],
    cur: &KinematicFrame,
    memory: &ResolverMemory<S>,
) {
    let mut w = Writer { buf, pos: 0 };
    w.put(TAG);
    w.put(f64::from(u8::from(primed)));
    w.slice(state);
    w.slice(&cur.x);
    w.slice(&cur.zeta);
    w.put(cur.h);
    write_diagnostics(&mut w, &cur.diagnostics);
    write_resolver_memory(&mut w, memory);
    debug_assert_eq!(w.pos, w.buf.len());
}

fn write_diagnostics(w: &mut Writer, d: &Diagnostics) {
    put_figures(w, d);
    w.slice(&d.end_effector);
    w.slice(&d.ep);
    w.slice(&d.es);
    put_conflict_damping(w, d);
    w.put(d.task_scale);
    w.put(f64::from(d.saturated));
    put_task_residual(w, d);
}

fn put_station<S: StationMemory>(w: &mut Writer, s: Option<&S>) {
    w.put(f64::from(u8::from(s.is_some())));
    let out = &mut w.buf[w.pos..w.pos + S::LEN];
    match s {
        Some(s) => s.write_values(out),
        None => out.fill(0.0),
    }
    w.pos += S::LEN;
}

/// Write the resolver's memory `m` (the last row of the module docs' table).
pub(crate) fn write_resolver_memory<S: StationMemory>(w: &mut Writer, m: &ResolverMemory<S>) {
    w.option(m.prev_rho.as_ref().map(std::slice::from_ref), 1);
    put_station(w, m.prev_pose.as_ref());
    match m.latch {
        Some(l) => {
            w.put(1.0);
            w.put(l.gamma);
            w.put(l.rho_dot);
            match l.station {
                StationLatch::Error(e) => {
                    w.put(0.0);
                    w.slice(&e);
                    for _ in 0..S::LEN {
                        w.put(0.0);
                    }
                }
                StationLatch::Target(s) => {
                    w.put(1.0);
                    w.slice(&[0.0; MAX_VEHICLE_DOF]);
                    s.write_values(&mut w.buf[w.pos..w.pos + S::LEN]);
                    w.pos += S::LEN;
                }
            }
        }
        None => {
            for _ in 0..4 + MAX_VEHICLE_DOF + S::LEN {
                w.put(0.0);
            }
        }
    }
}

/// Entries of a resolver's memory on its own, in the layout of its section of
/// a kinematic loop's memory (see the module docs): `13 + 2 L`.
pub const fn resolver_memory_len<S: StationMemory>() -> usize {
    13 + 2 * S::LEN
}

/// Write a resolver's memory into `buf` ([`resolver_memory_len`] long), as
/// its section of a loop's memory. Does not allocate.
pub fn save_resolver_memory<S: StationMemory>(
    memory: &ResolverMemory<S>,
    buf: &mut [f64],
) -> Result<()> {
    crate::error::check_len(
        "resolver memory buffer",
        resolver_memory_len::<S>(),
        buf.len(),
    )?;
    let mut w = Writer { buf, pos: 0 };
    write_resolver_memory(&mut w, memory);
    debug_assert_eq!(w.pos, w.buf.len());
    Ok(())
}

/// The resolver's memory of `buf` (as [`save_resolver_memory`] writes it),
/// checked as a loop's memory is: flags 0 or 1, values finite, the entries of
/// an absent item +0.0; anything no resolver could have written is refused.
pub fn parse_resolver_memory<S: StationMemory>(buf: &[f64]) -> Result<ResolverMemory<S>> {
    crate::error::check_len(
        "resolver memory buffer",
        resolver_memory_len::<S>(),
        buf.len(),
    )?;
    let mut r = Reader { buf, pos: 0 };
    let memory = read_resolver_memory(&mut r)?;
    debug_assert_eq!(r.pos, buf.len());
    Ok(memory)
}

/// The parts of a checked memory buffer.
pub(super) struct Parsed<'a, S> {
    pub(super) primed: bool,
    pub(super) state: &'a [f64],
    pub(super) x: &'a [f64],
    pub(super) zeta: &'a [f64],
    pub(super) h: f64,
    pub(super) diagnostics: Diagnostics,
    pub(super) memory: ResolverMemory<S>,
}

/// Check a memory buffer (of [`memory_len`]) without applying it.
pub(super) fn parse<S: StationMemory>(
    buf: &[f64],
    n_coords: usize,
    n_dof: usize,
) -> Result<Parsed<'_, S>> {
    let mut r = Reader { buf, pos: 0 };
    let primed = r.header(TAG, "a kinematic control loop")?;
    let state = r.take(n_coords);
    let x = r.take(n_coords);
    let zeta = r.take(n_dof);
    if !state.iter().chain(x).chain(zeta).all(|v| v.is_finite()) {
        return Err(invalid_memory(
            "a reference or output vector",
            "is not finite",
        ));
    }
    let h = r.finite("h")?;
    if h < 0.0 {
        return Err(invalid_memory("h", "is negative"));
    }
    let diagnostics = read_diagnostics(&mut r, n_dof)?;
    let memory = read_resolver_memory(&mut r)?;
    debug_assert_eq!(r.pos, buf.len());
    Ok(Parsed {
        primed,
        state,
        x,
        zeta,
        h,
        diagnostics,
        memory,
    })
}

fn read_diagnostics(r: &mut Reader, n_dof: usize) -> Result<Diagnostics> {
    let mut d = read_figures(r)?;
    d.end_effector = r.array("diagnostics.end_effector")?;
    d.ep = r.array("diagnostics.ep")?;
    d.es = r.array("diagnostics.es")?;
    read_conflict_damping(r, &mut d)?;
    d.task_scale = r.finite("diagnostics.task_scale")?;
    let s = r.finite("diagnostics.saturated")?;
    if !(s >= 0.0 && s <= n_dof as f64 && s.fract() == 0.0) {
        return Err(invalid_memory(
            "diagnostics.saturated",
            "is not a count of velocity coordinates",
        ));
    }
    d.saturated = s as u32;
    read_task_residual(r, &mut d)?;
    Ok(d)
}

fn take_station<S: StationMemory>(r: &mut Reader, what: &'static str) -> Result<S> {
    let v = r.take(S::LEN);
    if !v.iter().all(|x| x.is_finite()) {
        return Err(invalid_memory(what, "is not finite"));
    }
    S::read_values(v)
}

/// Read and check a resolver's memory written by [`write_resolver_memory`].
pub(crate) fn read_resolver_memory<S: StationMemory>(r: &mut Reader) -> Result<ResolverMemory<S>> {
    let prev_rho = r.option::<1>("resolver.prev_rho")?.map(|v| v[0]);
    let has_pose = r.flag("resolver.prev_pose flag")?;
    let prev_pose = if has_pose {
        Some(take_station::<S>(r, "resolver.prev_pose")?)
    } else {
        r.unused(S::LEN, "resolver.prev_pose")?;
        None
    };
    let latch = if r.flag("resolver.latch flag")? {
        let gamma = r.finite("resolver.latch.gamma")?;
        let rho_dot = r.finite("resolver.latch.rho_dot")?;
        let station = if r.flag("resolver.latch.station kind")? {
            r.unused(MAX_VEHICLE_DOF, "resolver.latch.error")?;
            StationLatch::Target(take_station::<S>(r, "resolver.latch.target")?)
        } else {
            let error = r.array::<MAX_VEHICLE_DOF>("resolver.latch.error")?;
            r.unused(S::LEN, "resolver.latch.target")?;
            StationLatch::Error(error)
        };
        Some(StepLatch {
            gamma,
            rho_dot,
            station,
        })
    } else {
        // gamma, rho_dot, the station's kind, the error and the target.
        r.unused(3 + MAX_VEHICLE_DOF + S::LEN, "resolver.latch")?;
        None
    };
    Ok(ResolverMemory {
        prev_rho,
        prev_pose,
        latch,
    })
}
