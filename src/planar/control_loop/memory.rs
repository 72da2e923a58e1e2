//! The layout of a [`super::ControlLoop`]'s saved memory and its checks:
//! writers and readers over a caller's `f64` buffer (no allocation), every
//! flag checked to be 0 or 1 and every value finite, so that a buffer a loop
//! cannot have written is refused before anything is applied.

use crate::control_loop::memory::{invalid_memory, Reader, Writer};
use crate::control_loop::StepInfo;
use crate::error::Result;
use crate::planar::dynamics::SaturationReport;
use crate::planar::trajectory::TaskSample;
use crate::resolver::{Diagnostics, ResolverMemory, StationLatch, StepLatch};

/// Layout tag of a saved memory (first entry).
pub(super) const MEMORY_TAG: f64 = 20_261_222.01;
/// Entries of a saved memory besides the `n_dof`-long vectors: tag, primed,
/// `h`, saturation bits, the step's time and command (7), the diagnostics
/// (17), the resolver's memory (13).
pub(super) const MEMORY_SCALARS: usize = 4 + 7 + DIAG_LEN + RESOLVER_MEMORY_LEN;
/// Vectors of a saved memory: the reference state and a frame's nine.
pub(super) const MEMORY_VECTORS: usize = 10;
const DIAG_LEN: usize = 17;
const RESOLVER_MEMORY_LEN: usize = 13;

pub(super) fn write_diagnostics(w: &mut Writer, d: &Diagnostics) {
    w.put(d.rho);
    w.put(d.sigma_min);
    w.put(d.k);
    w.put(d.gamma);
    w.put(d.rho_dot);
    // The planar model's entries (the rest are 0).
    w.slice(&d.end_effector[..3]);
    w.slice(&d.ep[..2]);
    w.slice(&d.es[..3]);
    // `conflict` is NaN for the schemes that have none.
    let has_conflict = !d.conflict.is_nan();
    w.put(f64::from(u8::from(has_conflict)));
    w.put(if has_conflict { d.conflict } else { 0.0 });
    w.put(d.damping);
    w.put(d.task_residual);
}

fn read_diagnostics(r: &mut Reader) -> Result<Diagnostics> {
    let mut d = Diagnostics {
        rho: r.finite("diagnostics.rho")?,
        sigma_min: r.finite("diagnostics.sigma_min")?,
        k: r.finite("diagnostics.k")?,
        gamma: r.finite("diagnostics.gamma")?,
        rho_dot: r.finite("diagnostics.rho_dot")?,
        ..Diagnostics::default()
    };
    let ee: [f64; 3] = r.array("diagnostics.end_effector")?;
    let ep: [f64; 2] = r.array("diagnostics.ep")?;
    let es: [f64; 3] = r.array("diagnostics.es")?;
    d.end_effector[..3].copy_from_slice(&ee);
    d.ep[..2].copy_from_slice(&ep);
    d.es[..3].copy_from_slice(&es);
    d.conflict = if r.flag("diagnostics.conflict flag")? {
        r.finite("diagnostics.conflict")?
    } else {
        r.unused(1, "diagnostics.conflict")?;
        f64::NAN
    };
    d.damping = r.finite("diagnostics.damping")?;
    d.task_residual = r.finite("diagnostics.task_residual")?;
    if d.task_residual < 0.0 {
        return Err(invalid_memory(
            "diagnostics.task_residual",
            "is negative, which no residual is",
        ));
    }
    Ok(d)
}

pub(super) fn write_resolver_memory(w: &mut Writer, m: &ResolverMemory<[f64; 3]>) {
    w.option(m.prev_rho.as_ref().map(std::slice::from_ref), 1);
    w.option(m.prev_pose.as_ref().map(|p| &p[..]), 3);
    match m.latch {
        Some(l) => {
            w.put(1.0);
            w.put(l.gamma);
            w.put(l.rho_dot);
            let (kind, v) = match l.station {
                StationLatch::Error(e) => (0.0, [e[0], e[1], e[2]]),
                StationLatch::Target(x) => (1.0, x),
            };
            w.put(kind);
            w.slice(&v);
        }
        None => {
            for _ in 0..7 {
                w.put(0.0);
            }
        }
    }
}

fn read_resolver_memory(r: &mut Reader) -> Result<ResolverMemory<[f64; 3]>> {
    let prev_rho = r.option::<1>("resolver.prev_rho")?.map(|v| v[0]);
    let prev_pose = r.option::<3>("resolver.prev_pose")?;
    let latch = if r.flag("resolver.latch flag")? {
        let gamma = r.finite("resolver.latch.gamma")?;
        let rho_dot = r.finite("resolver.latch.rho_dot")?;
        let target = r.flag("resolver.latch.station kind")?;
        let v = r.array::<3>("resolver.latch.station")?;
        Some(StepLatch {
            gamma,
            rho_dot,
            station: if target {
                StationLatch::Target(v)
            } else {
                StationLatch::Error([v[0], v[1], v[2], 0.0, 0.0, 0.0])
            },
        })
    } else {
        // gamma, rho_dot, the station's kind and its 3 values.
        r.unused(6, "resolver.latch")?;
        None
    };
    Ok(ResolverMemory {
        prev_rho,
        prev_pose,
        latch,
    })
}

/// The scalars of a checked memory buffer.
pub(super) struct ParsedMemory {
    pub(super) primed: bool,
    pub(super) h: f64,
    pub(super) saturation: SaturationReport,
    pub(super) info: StepInfo<TaskSample>,
    pub(super) memory: ResolverMemory<[f64; 3]>,
}

pub(super) fn parse_memory(buf: &[f64], n: usize) -> Result<ParsedMemory> {
    let mut r = Reader { buf, pos: 0 };
    if r.get().to_bits() != MEMORY_TAG.to_bits() {
        return Err(invalid_memory(
            "the layout tag",
            "is not a control loop's (not a saved memory, or another version)",
        ));
    }
    let primed = r.flag("the primed flag")?;
    let vectors = r.take(MEMORY_VECTORS * n);
    if !vectors.iter().all(|v| v.is_finite()) {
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
    let max_bits = if n >= 64 {
        u64::MAX as f64
    } else {
        ((1u64 << n) - 1) as f64
    };
    if !(bits >= 0.0 && bits <= max_bits && bits.fract() == 0.0) {
        return Err(invalid_memory(
            "the saturation flags",
            "are not flags of the channels",
        ));
    }
    let saturation = SaturationReport::from_bits(bits as u64);
    let time = r.finite("the step's time")?;
    let position = r.array("the command position")?;
    let velocity = r.array("the command velocity")?;
    let acceleration = r.array("the command acceleration")?;
    let diagnostics = read_diagnostics(&mut r)?;
    let memory = read_resolver_memory(&mut r)?;
    debug_assert_eq!(r.pos, buf.len());
    Ok(ParsedMemory {
        primed,
        h,
        saturation,
        info: StepInfo {
            time,
            reference: TaskSample {
                position,
                velocity,
                acceleration,
            },
            diagnostics,
        },
        memory,
    })
}
