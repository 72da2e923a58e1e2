//! The layout of a [`super::TorqueControlLoop`]'s saved memory, for any model
//! that says how its command is written as numbers ([`CommandRecord`]) and
//! whose station pose is ([`StationMemory`]):
//!
//! | entries | content |
//! |---|---|
//! | 1 | layout tag `20261222.01` |
//! | 1 | primed flag (0 or 1) |
//! | `n_coords` | the integrated reference `x_d(t_k+1)` |
//! | `2 n_coords + 4 n_dof + n_tau + n_f + n_v` | the last tick's frame: `x_d(t_k)`, `zeta_d(t_k)`, `zeta_d(t_k-1)`, the step's end `x_d`, `zeta_d`, `zeta_d'(t_k)`, `tau`, `tau` before saturation, the commanded acceleration |
//! | 2 | the step's `h`, the saturation mask |
//! | `1 + R` | the step's time and command |
//! | `9 + E + m + u` (`+ 2`) | the diagnostics: `rho`, `sigma_min`, `k`, `gamma`, `rho_dot`, the end effector's `E`, `e_p`'s `m`, `e_s`'s `u`, conflict flag and value, damping (and, for a model with limits, the task scale and the saturated count), the task residual |
//! | `2 + (1 + L) + (4 + max(u, L))` | the resolver's memory: previous `rho` and pose (flag + value each), the latch (flag, `gamma`, `rho_dot`, station kind, station error `u` or target `L` in one slot) |
//!
//! with `m` task rows, `u` vehicle velocity coordinates, `n_v` the law's
//! generalised velocity, `n_tau` its outputs, `n_f` its demand, `E` = [`CommandRecord::END_EFFECTOR_LEN`],
//! `R` = [`CommandRecord::REFERENCE_LEN`], `L` = [`StationMemory::LEN`]. For the planar model
//! (`n_coords = n_dof = n_v = n_tau = n_f = n`, `m = 2`, `u = 3`, `E = 3`, `R = 6`,
//! `L = 3`, no limits) that is `10 n + 41` entries. Every flag is checked to
//! be 0 or 1, every value finite and every unused entry +0.0 before anything
//! is applied; nothing allocates.

use super::kinematic_memory::StationMemory;
use super::memory::{
    invalid_memory, put_conflict_damping, put_figures, put_task_residual, read_conflict_damping,
    read_figures, read_task_residual, Reader, Writer,
};
use super::torque_law::ChannelFlags;
use super::StepInfo;
use crate::error::Result;
use crate::resolver::{Diagnostics, ResolverMemory, StationLatch, StepLatch};
use crate::task_model::{TaskModel, END_EFFECTOR_LEN, MAX_TASK_ROWS, MAX_VEHICLE_DOF};

/// Layout tag of a torque-level loop's memory (first entry).
const TAG: f64 = 20_261_222.01;

/// How a model's command ([`TaskModel::Reference`]) is checked and written as
/// numbers, and how much of the diagnostics' end-effector record it fills.
pub trait CommandRecord: TaskModel {
    /// Entries of [`Diagnostics::end_effector`] the model fills (at most
    /// [`END_EFFECTOR_LEN`]).
    const END_EFFECTOR_LEN: usize;
    /// Numbers of one command.
    const REFERENCE_LEN: usize;
    /// Refuse a command with a non-finite entry.
    fn check_reference(reference: &Self::Reference) -> Result<()>;
    /// Write `reference` into `out` (`REFERENCE_LEN` long).
    fn write_reference(reference: &Self::Reference, out: &mut [f64]);
    /// The command of `values` (`REFERENCE_LEN` long, finite).
    fn read_reference(values: &[f64]) -> Self::Reference;
}

/// The dimensions a memory's layout depends on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) struct Dims {
    pub(super) n_coords: usize,
    pub(super) n_dof: usize,
    pub(super) n_velocity: usize,
    pub(super) n_outputs: usize,
    pub(super) n_demand: usize,
    pub(super) task_rows: usize,
    pub(super) n_vehicle: usize,
    /// Whether the diagnostics carry the limit stage's figures.
    pub(super) limits: bool,
}

impl Dims {
    /// Lengths of the frame's nine vectors, in the layout's order.
    pub(super) fn frame(&self) -> [usize; 9] {
        let (nc, n, nv) = (self.n_coords, self.n_dof, self.n_velocity);
        [nc, n, n, nc, n, n, self.n_outputs, self.n_demand, nv]
    }

    fn diagnostics<M: CommandRecord>(&self) -> usize {
        9 + M::END_EFFECTOR_LEN + self.task_rows + self.n_vehicle + 2 * usize::from(self.limits)
    }

    /// The latch's slot for a station error or target.
    fn slot<S: StationMemory>(&self) -> usize {
        self.n_vehicle.max(S::LEN)
    }

    /// Entries of a memory.
    pub(super) fn memory_len<M: CommandRecord>(&self) -> usize
    where
        M::Station: StationMemory,
    {
        let frame: usize = self.frame().iter().sum();
        let resolver = 2 + (1 + <M::Station as StationMemory>::LEN) + 4 + self.slot::<M::Station>();
        2 + self.n_coords + frame + 3 + M::REFERENCE_LEN + self.diagnostics::<M>() + resolver
    }
}

/// What a memory holds besides the frame's vectors.
#[derive(Debug, Clone, Copy)]
pub(super) struct Scalars<R, F, S> {
    pub(super) primed: bool,
    pub(super) h: f64,
    pub(super) saturation: F,
    pub(super) info: StepInfo<R>,
    pub(super) memory: ResolverMemory<S>,
}

/// Write a memory (`buf` of [`Dims::memory_len`]).
pub(super) fn save<M: CommandRecord, F: ChannelFlags>(
    buf: &mut [f64],
    dims: &Dims,
    state: &[f64],
    frame: [&[f64]; 9],
    s: &Scalars<M::Reference, F, M::Station>,
) where
    M::Station: StationMemory,
{
    let mut w = Writer { buf, pos: 0 };
    w.put(TAG);
    w.put(f64::from(u8::from(s.primed)));
    w.slice(state);
    for v in frame {
        w.slice(v);
    }
    w.put(s.h);
    w.put(s.saturation.bits() as f64);
    w.put(s.info.time);
    M::write_reference(
        &s.info.reference,
        &mut w.buf[w.pos..w.pos + M::REFERENCE_LEN],
    );
    w.pos += M::REFERENCE_LEN;
    write_diagnostics::<M>(&mut w, dims, &s.info.diagnostics);
    write_resolver_memory(&mut w, dims, &s.memory);
    debug_assert_eq!(w.pos, w.buf.len());
}

fn write_diagnostics<M: CommandRecord>(w: &mut Writer, dims: &Dims, d: &Diagnostics) {
    put_figures(w, d);
    w.slice(&d.end_effector[..M::END_EFFECTOR_LEN]);
    w.slice(&d.ep[..dims.task_rows]);
    w.slice(&d.es[..dims.n_vehicle]);
    put_conflict_damping(w, d);
    if dims.limits {
        w.put(d.task_scale);
        w.put(f64::from(d.saturated));
    }
    put_task_residual(w, d);
}

fn write_resolver_memory<S: StationMemory>(w: &mut Writer, dims: &Dims, m: &ResolverMemory<S>) {
    let slot = dims.slot::<S>();
    w.option(m.prev_rho.as_ref().map(std::slice::from_ref), 1);
    w.put(f64::from(u8::from(m.prev_pose.is_some())));
    let out = &mut w.buf[w.pos..w.pos + S::LEN];
    match &m.prev_pose {
        Some(p) => p.write_values(out),
        None => out.fill(0.0),
    }
    w.pos += S::LEN;
    match m.latch {
        Some(l) => {
            w.put(1.0);
            w.put(l.gamma);
            w.put(l.rho_dot);
            w.put(match l.station {
                StationLatch::Error(_) => 0.0,
                StationLatch::Target(_) => 1.0,
            });
            let out = &mut w.buf[w.pos..w.pos + slot];
            out.fill(0.0);
            match l.station {
                StationLatch::Error(e) => {
                    out[..dims.n_vehicle].copy_from_slice(&e[..dims.n_vehicle]);
                }
                StationLatch::Target(x) => x.write_values(&mut out[..S::LEN]),
            }
            w.pos += slot;
        }
        None => {
            for _ in 0..4 + slot {
                w.put(0.0);
            }
        }
    }
}

/// A checked memory buffer: the reference state, the frame's vectors and the
/// rest, nothing applied yet.
pub(super) struct Parsed<'a, R, F, S> {
    pub(super) state: &'a [f64],
    pub(super) frame: [&'a [f64]; 9],
    pub(super) scalars: Scalars<R, F, S>,
}

/// Check a memory buffer (of [`Dims::memory_len`]) without applying it.
#[allow(clippy::type_complexity)]
pub(super) fn parse<'a, M: CommandRecord, F: ChannelFlags>(
    buf: &'a [f64],
    dims: &Dims,
) -> Result<Parsed<'a, M::Reference, F, M::Station>>
where
    M::Station: StationMemory,
{
    let mut r = Reader { buf, pos: 0 };
    let primed = r.header(TAG, "a control loop")?;
    let state = r.take(dims.n_coords);
    let lens = dims.frame();
    let frame: [&[f64]; 9] = std::array::from_fn(|i| r.take(lens[i]));
    if !state
        .iter()
        .chain(frame.iter().copied().flatten())
        .all(|v| v.is_finite())
    {
        return Err(invalid_memory(
            "a reference or output vector",
            "is not finite",
        ));
    }
    let h = r.finite("h")?;
    if h < 0.0 {
        return Err(invalid_memory("h", "is negative"));
    }
    let bits = r.get();
    let max_bits = if dims.n_outputs >= 64 {
        u64::MAX as f64
    } else {
        ((1u64 << dims.n_outputs) - 1) as f64
    };
    if !(bits >= 0.0 && bits <= max_bits && bits.fract() == 0.0) {
        return Err(invalid_memory(
            "the saturation flags",
            "are not flags of the channels",
        ));
    }
    let time = r.finite("the step's time")?;
    let reference = M::read_reference(r.finite_slice(M::REFERENCE_LEN, "the command")?);
    let diagnostics = read_diagnostics::<M>(&mut r, dims)?;
    let memory = read_resolver_memory(&mut r, dims)?;
    debug_assert_eq!(r.pos, buf.len());
    Ok(Parsed {
        state,
        frame,
        scalars: Scalars {
            primed,
            h,
            saturation: F::from_bits(bits as u64),
            info: StepInfo {
                time,
                reference,
                diagnostics,
            },
            memory,
        },
    })
}

fn read_diagnostics<M: CommandRecord>(r: &mut Reader, dims: &Dims) -> Result<Diagnostics> {
    let mut d = read_figures(r)?;
    let (e, m, u) = (M::END_EFFECTOR_LEN, dims.task_rows, dims.n_vehicle);
    debug_assert!(e <= END_EFFECTOR_LEN && m <= MAX_TASK_ROWS && u <= MAX_VEHICLE_DOF);
    d.end_effector[..e].copy_from_slice(r.finite_slice(e, "diagnostics.end_effector")?);
    d.ep[..m].copy_from_slice(r.finite_slice(m, "diagnostics.ep")?);
    d.es[..u].copy_from_slice(r.finite_slice(u, "diagnostics.es")?);
    read_conflict_damping(r, &mut d)?;
    if dims.limits {
        d.task_scale = r.finite("diagnostics.task_scale")?;
        let s = r.finite("diagnostics.saturated")?;
        if !(s >= 0.0 && s <= dims.n_dof as f64 && s.fract() == 0.0) {
            return Err(invalid_memory(
                "diagnostics.saturated",
                "is not a count of velocity coordinates",
            ));
        }
        d.saturated = s as u32;
    }
    read_task_residual(r, &mut d)?;
    Ok(d)
}

fn read_resolver_memory<S: StationMemory>(
    r: &mut Reader,
    dims: &Dims,
) -> Result<ResolverMemory<S>> {
    let (slot, u) = (dims.slot::<S>(), dims.n_vehicle);
    let prev_rho = r.option::<1>("resolver.prev_rho")?.map(|v| v[0]);
    let prev_pose = if r.flag("resolver.prev_pose")? {
        Some(S::read_values(
            r.finite_slice(S::LEN, "resolver.prev_pose")?,
        )?)
    } else {
        r.unused(S::LEN, "resolver.prev_pose")?;
        None
    };
    let latch = if r.flag("resolver.latch flag")? {
        let gamma = r.finite("resolver.latch.gamma")?;
        let rho_dot = r.finite("resolver.latch.rho_dot")?;
        let target = r.flag("resolver.latch.station kind")?;
        let (used, what) = if target {
            (S::LEN, "resolver.latch.target")
        } else {
            (u, "resolver.latch.error")
        };
        let values = r.finite_slice(used, what)?;
        r.unused(slot - used, what)?;
        let station = if target {
            StationLatch::Target(S::read_values(values)?)
        } else {
            let mut e = [0.0; MAX_VEHICLE_DOF];
            e[..u].copy_from_slice(values);
            StationLatch::Error(e)
        };
        Some(StepLatch {
            gamma,
            rho_dot,
            station,
        })
    } else {
        // gamma, rho_dot, the station's kind and its slot.
        r.unused(3 + slot, "resolver.latch")?;
        None
    };
    Ok(ResolverMemory {
        prev_rho,
        prev_pose,
        latch,
    })
}
