//! The resolver's parameter block of every controller FMU, declared once:
//! `resolver.Winv[1..n]` (Eq. 20), `resolver.Kp[1..m]`, `resolver.Ks[1..u]`
//! (Eq. 16), `resolver.lambda` (Eqs. 4, 19) and `resolver.rho_bar` (Fig. 1),
//! in this order, with their ranges; the gains tunable. What differs between
//! the models (the names of the coordinates and task rows, the unit of
//! `rho`) is handed in as [`ResolverTexts`].

use crate::fmi::variables::{Values, Variable, VariableTable};
use crate::resolver::ResolverParams;

/// The descriptions of a model's resolver block.
pub struct ResolverTexts<'a> {
    /// Description of `resolver.Winv[i + 1]`.
    pub winv: &'a dyn Fn(usize) -> String,
    /// Description of `resolver.Kp[i + 1]`.
    pub kp: &'a dyn Fn(usize) -> String,
    /// Description of `resolver.Ks[i + 1]`.
    pub ks: &'a dyn Fn(usize) -> String,
    /// Unit of `rho` (and so of `rho_bar`): `m2` on the planar arm, `1` for
    /// the spatial index, normalised by the arm's reach.
    pub rho_unit: &'static str,
    /// Description of `resolver.rho_bar`.
    pub rho_bar: &'a str,
    /// Smallest `rho_bar` accepted.
    pub rho_bar_min: f64,
}

/// Value references of the block (the first of each vector).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ResolverBlock {
    /// `resolver.Winv[1]`.
    pub winv: u32,
    /// `resolver.Kp[1]`.
    pub kp: u32,
    /// `resolver.Ks[1]`.
    pub ks: u32,
    /// `resolver.lambda`.
    pub lambda: u32,
    /// `resolver.rho_bar`.
    pub rho_bar: u32,
}

impl ResolverBlock {
    /// Push the block with the start values of `p` (`W^-1` of `p.winv.len()`
    /// entries, `K_p` of `p.kp.len()`, `K_s` of `p.ks.len()`).
    pub fn push<S>(t: &mut VariableTable, p: &ResolverParams<S>, texts: &ResolverTexts) -> Self {
        let winv = t.len() as u32;
        for (i, &w) in p.winv.iter().enumerate() {
            t.push(
                Variable::real(format!("resolver.Winv[{}]", i + 1), "1", (texts.winv)(i))
                    .param(w)
                    .min(1e-12),
            );
        }
        let gain =
            |t: &mut VariableTable, name: &str, values: &[f64], text: &dyn Fn(usize) -> String| {
                let first = t.len() as u32;
                for (i, &g) in values.iter().enumerate() {
                    t.push(
                        Variable::real(format!("resolver.{name}[{}]", i + 1), "1/s", text(i))
                            .param(g)
                            .tunable()
                            .min(0.0),
                    );
                }
                first
            };
        let kp = gain(t, "Kp", &p.kp, texts.kp);
        let ks = gain(t, "Ks", &p.ks, texts.ks);
        let lambda = t.push(
            Variable::real(
                "resolver.lambda",
                "1",
                "Gain lambda of the mobility-index gradient (Eqs. 4, 19)",
            )
            .param(p.lambda)
            .tunable()
            .min(0.0),
        );
        let rho_bar = t.push(
            Variable::real("resolver.rho_bar", texts.rho_unit, texts.rho_bar)
                .param(p.rho_bar)
                .tunable()
                .min(texts.rho_bar_min),
        );
        ResolverBlock {
            winv,
            kp,
            ks,
            lambda,
            rho_bar,
        }
    }

    /// Read the block's values into `p` (its vectors keep their lengths; no
    /// allocation).
    pub fn read<S>(&self, v: &Values, p: &mut ResolverParams<S>) {
        self.read_gains(v, p);
        let n = p.winv.len();
        p.winv.copy_from_slice(v.slice(self.winv, n));
    }

    /// Read the tunable part (`K_p`, `K_s`, `lambda`, `rho_bar`) into `p`: what
    /// may change during a run.
    pub fn read_gains<S>(&self, v: &Values, p: &mut ResolverParams<S>) {
        let (m, u) = (p.kp.len(), p.ks.len());
        p.kp.copy_from_slice(v.slice(self.kp, m));
        p.ks.copy_from_slice(v.slice(self.ks, u));
        p.lambda = v.get(self.lambda);
        p.rho_bar = v.get(self.rho_bar);
    }
}

/// Apply the gains a host retuned between steps: `read` fills `scratch`
/// (first a copy of `params`) from the values; only when that differs from
/// `params` is it handed to `apply` (the controller's resolver), and `params`
/// follows it. A refusal by `apply` leaves `params` as it was.
pub(crate) fn retune_resolver<S>(
    params: &mut ResolverParams<S>,
    scratch: &mut ResolverParams<S>,
    read: impl FnOnce(&mut ResolverParams<S>),
    apply: impl FnOnce(&ResolverParams<S>) -> crate::error::Result<()>,
) -> crate::error::Result<()>
where
    ResolverParams<S>: Clone + PartialEq,
{
    scratch.clone_from(params);
    read(scratch);
    if scratch == params {
        return Ok(());
    }
    apply(scratch)?;
    params.clone_from(scratch);
    Ok(())
}
