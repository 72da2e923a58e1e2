//! The primitives of every saved controller memory: a writer and a reader
//! over a caller's `f64` buffer (no allocation), with flags checked to be 0 or
//! 1, values to be finite and the entries of an absent item to be the +0.0
//! the writer puts there, so that a buffer no loop wrote is refused before
//! anything is applied (and an accepted one is saved again bit for bit). The layouts themselves live with the loops
//! ([`super::kinematic_memory`], [`super::torque_memory`]).

use crate::error::{check_finite, Error, Result};
use crate::resolver::Diagnostics;

pub(crate) struct Writer<'a> {
    pub(crate) buf: &'a mut [f64],
    pub(crate) pos: usize,
}

impl Writer<'_> {
    pub(crate) fn put(&mut self, v: f64) {
        self.buf[self.pos] = v;
        self.pos += 1;
    }

    pub(crate) fn slice(&mut self, s: &[f64]) {
        self.buf[self.pos..self.pos + s.len()].copy_from_slice(s);
        self.pos += s.len();
    }

    pub(crate) fn option(&mut self, v: Option<&[f64]>, len: usize) {
        match v {
            Some(s) => {
                self.put(1.0);
                self.slice(s);
            }
            None => {
                self.put(0.0);
                for _ in 0..len {
                    self.put(0.0);
                }
            }
        }
    }
}

pub(crate) struct Reader<'a> {
    pub(crate) buf: &'a [f64],
    pub(crate) pos: usize,
}

impl<'a> Reader<'a> {
    pub(crate) fn take(&mut self, n: usize) -> &'a [f64] {
        let s = &self.buf[self.pos..self.pos + n];
        self.pos += n;
        s
    }

    pub(crate) fn get(&mut self) -> f64 {
        self.take(1)[0]
    }

    pub(crate) fn finite(&mut self, what: &'static str) -> Result<f64> {
        let v = self.get();
        if v.is_finite() {
            Ok(v)
        } else {
            Err(invalid_memory(what, "is not finite"))
        }
    }

    /// A memory's first two entries: the layout tag `tag` (refused unless it
    /// is bit for bit, naming `kind`, the loop whose layout it is) and the
    /// primed flag, returned.
    pub(crate) fn header(&mut self, tag: f64, kind: &str) -> Result<bool> {
        if self.get().to_bits() != tag.to_bits() {
            return Err(invalid_memory(
                "the layout tag",
                &format!("is not {kind}'s (not a saved memory, or another version)"),
            ));
        }
        self.flag("the primed flag")
    }

    /// The next `n` values, each finite.
    pub(crate) fn finite_slice(&mut self, n: usize, what: &'static str) -> Result<&'a [f64]> {
        let s = self.take(n);
        if s.iter().all(|v| v.is_finite()) {
            Ok(s)
        } else {
            Err(invalid_memory(what, "is not finite"))
        }
    }

    pub(crate) fn array<const N: usize>(&mut self, what: &'static str) -> Result<[f64; N]> {
        let s = self.take(N);
        check_finite(what, s).map_err(|_| invalid_memory(what, "is not finite"))?;
        Ok(std::array::from_fn(|i| s[i]))
    }

    /// A flag 0 or 1.
    pub(crate) fn flag(&mut self, what: &'static str) -> Result<bool> {
        let v = self.get();
        if v.to_bits() == 0f64.to_bits() {
            Ok(false)
        } else if v == 1.0 {
            Ok(true)
        } else {
            Err(invalid_memory(what, "is not a flag (0 or 1)"))
        }
    }

    /// `n` entries the writer leaves unused: each must be +0.0, as written.
    pub(crate) fn unused(&mut self, n: usize, what: &'static str) -> Result<()> {
        let s = self.take(n);
        if s.iter().all(|v| v.to_bits() == 0) {
            Ok(())
        } else {
            Err(invalid_memory(
                what,
                "is absent but its entries are not 0 (no loop writes that)",
            ))
        }
    }

    pub(crate) fn option<const N: usize>(
        &mut self,
        what: &'static str,
    ) -> Result<Option<[f64; N]>> {
        if self.flag(what)? {
            Ok(Some(self.array::<N>(what)?))
        } else {
            self.unused(N, what)?;
            Ok(None)
        }
    }
}

/// The five figures that open every saved diagnostics record: `rho`,
/// `sigma_min`, `k`, `gamma`, `rho_dot`.
pub(crate) fn put_figures(w: &mut Writer, d: &Diagnostics) {
    w.slice(&[d.rho, d.sigma_min, d.k, d.gamma, d.rho_dot]);
}

/// The diagnostics of [`put_figures`]' entries, the rest default.
pub(crate) fn read_figures(r: &mut Reader) -> Result<Diagnostics> {
    Ok(Diagnostics {
        rho: r.finite("diagnostics.rho")?,
        sigma_min: r.finite("diagnostics.sigma_min")?,
        k: r.finite("diagnostics.k")?,
        gamma: r.finite("diagnostics.gamma")?,
        rho_dot: r.finite("diagnostics.rho_dot")?,
        ..Diagnostics::default()
    })
}

/// The conflict (a flag and the value: `conflict` is NaN for the schemes that
/// have none) and the damping of a diagnostics record.
pub(crate) fn put_conflict_damping(w: &mut Writer, d: &Diagnostics) {
    let has_conflict = !d.conflict.is_nan();
    w.put(f64::from(u8::from(has_conflict)));
    w.put(if has_conflict { d.conflict } else { 0.0 });
    w.put(d.damping);
}

/// Read [`put_conflict_damping`]'s entries into `d`.
pub(crate) fn read_conflict_damping(r: &mut Reader, d: &mut Diagnostics) -> Result<()> {
    d.conflict = if r.flag("diagnostics.conflict flag")? {
        r.finite("diagnostics.conflict")?
    } else {
        r.unused(1, "diagnostics.conflict")?;
        f64::NAN
    };
    d.damping = r.finite("diagnostics.damping")?;
    Ok(())
}

/// The relative residual of the task equation (finite, not negative).
pub(crate) fn put_task_residual(w: &mut Writer, d: &Diagnostics) {
    w.put(d.task_residual);
}

/// Read [`put_task_residual`]'s entry into `d`, refusing a negative one.
pub(crate) fn read_task_residual(r: &mut Reader, d: &mut Diagnostics) -> Result<()> {
    d.task_residual = r.finite("diagnostics.task_residual")?;
    if d.task_residual < 0.0 {
        return Err(invalid_memory(
            "diagnostics.task_residual",
            "is negative, which no residual is",
        ));
    }
    Ok(())
}

pub(crate) fn invalid_memory(what: &'static str, why: &str) -> Error {
    Error::invalid("memory", format!("{what} {why}"))
}
