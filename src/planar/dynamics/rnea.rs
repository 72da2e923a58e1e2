//! Inverse dynamics and the force terms of Eq. (21) in one recursive
//! Newton-Euler pass, O(n): outward velocities and accelerations, inward
//! wrenches.

use super::*;

impl UrvmDynamics {
    /// The body-by-body evaluation of Eq. (21) (recursive Newton-Euler in
    /// Kirchhoff form): `out = [M q''] + [C q'] + [D q'] + [G]`, each bracket
    /// included by `terms`; `qdd = None` means zero. O(n): a forward pass
    /// computes each body's wrench (body frame, at its origin), a backward pass
    /// accumulates the wrenches of the outer bodies toward the vehicle, and the
    /// generalised force of joint `b` is the moment about joint `b` of
    /// everything outboard of it.
    pub(super) fn evaluate(
        &self,
        pose: &ChainPose,
        qd: &[f64],
        qdd: Option<&[f64]>,
        current: [f64; 2],
        terms: Terms,
        out: &mut [f64],
    ) {
        let nb = pose.nb;
        let acc = |i: usize| qdd.map_or(0.0, |a| a[i]);
        // WORLD force on each body and moment about its frame origin, as they
        // appear on the left of Eq. (21).
        let mut fw = [[0.0; 2]; MAX_BODIES];
        let mut mz = [0.0; MAX_BODIES];
        let mut vel = [qd[0], qd[1]];
        // WORLD acceleration of the frame origin: part linear in q'' and
        // velocity-product part.
        let mut acc_a = [acc(0), acc(1)];
        let mut acc_v = [0.0, 0.0];
        let mut w = qd[2];
        let mut wd = acc(2);
        let gravity = terms.gravity && self.g != [0.0; 2];
        for (b, body) in self.bodies.iter().enumerate() {
            if b > 0 {
                w += qd[VEHICLE_DOF + b - 1];
                wd += acc(VEHICLE_DOF + b - 1);
            }
            let (c, s) = (pose.cos[b], pose.sin[b]);
            let rt = |x: [f64; 2]| [c * x[0] + s * x[1], -s * x[0] + c * x[1]];
            let v = rt(vel);
            let vr = rt([vel[0] - current[0], vel[1] - current[1]]);
            let nu = Vector3::new(v[0], v[1], w);
            let nu_r = Vector3::new(vr[0], vr[1], w);
            let mut f = Vector3::zeros();
            if terms.inertia {
                let aa = rt(acc_a);
                f += body.total * Vector3::new(aa[0], aa[1], wd);
            }
            if terms.coriolis {
                // Body-frame derivative of the (relative) twist from the
                // velocity-product accelerations: R^T a_v - omega x v.
                let av = rt(acc_v);
                let alpha = Vector3::new(av[0] + w * nu[1], av[1] - w * nu[0], 0.0);
                let alpha_r = Vector3::new(av[0] + w * nu_r[1], av[1] - w * nu_r[0], 0.0);
                f += body.rigid * alpha + kirchhoff(&body.rigid, &nu);
                f += body.added * alpha_r + kirchhoff(&body.added, &nu_r);
            }
            if terms.drag {
                f += body.drag_force(&nu_r);
            }
            fw[b] = [c * f[0] - s * f[1], s * f[0] + c * f[1]];
            mz[b] = f[2];
            if gravity {
                // G = -J^T (weight) - J^T (buoyancy): weight m g at the centre
                // of mass, buoyancy -rho V g at the centre of buoyancy; their
                // moment about the origin is (m c_m - rho V c_b) x R^T g.
                let gb = rt(self.g);
                let k = body.net_moment;
                fw[b][0] -= body.net_mass * self.g[0];
                fw[b][1] -= body.net_mass * self.g[1];
                mz[b] -= k[0] * gb[1] - k[1] * gb[0];
            }
            // Propagate to the next joint along body x.
            let lev = body.lever;
            vel = [vel[0] - lev * w * s, vel[1] + lev * w * c];
            acc_a = [acc_a[0] - lev * wd * s, acc_a[1] + lev * wd * c];
            acc_v = [acc_v[0] - lev * w * w * c, acc_v[1] - lev * w * w * s];
        }
        // Backward pass: force and moment (about o_b) of bodies b..nb-1.
        let mut f_out = [0.0; 2];
        let mut m_out = 0.0;
        for b in (0..nb).rev() {
            if b + 1 < nb {
                let (o, o1) = (pose.origin[b], pose.origin[b + 1]);
                m_out += (o1[0] - o[0]) * f_out[1] - (o1[1] - o[1]) * f_out[0];
            }
            f_out = [f_out[0] + fw[b][0], f_out[1] + fw[b][1]];
            m_out += mz[b];
            if b > 0 {
                out[VEHICLE_DOF + b - 1] = m_out;
            }
        }
        out[0] = f_out[0];
        out[1] = f_out[1];
        out[2] = m_out;
    }

    /// The checked evaluation of the velocity-dependent `terms` shared by
    /// [`Self::coriolis_forces`] and [`Self::drag_forces`].
    pub(super) fn velocity_terms(
        &self,
        what: &'static str,
        q: &[f64],
        qd: &[f64],
        current: [f64; 2],
        terms: Terms,
        out: &mut [f64],
    ) -> Result<()> {
        self.check_q_qd(q, qd)?;
        check_finite("current", &current)?;
        check_len(what, self.n_dof(), out.len())?;
        let pose = ChainPose::new(&self.bodies, q);
        self.evaluate(&pose, qd, None, current, terms, out);
        Ok(())
    }

    /// `xi = C q' + D q' + G` of Eq. (22) (the model's non-linear effects), with
    /// the added-mass and drag terms on the velocity relative to `current`.
    pub fn nonlinear_effects(
        &self,
        q: &[f64],
        qd: &[f64],
        current: [f64; 2],
        out: &mut [f64],
    ) -> Result<()> {
        self.check_q_qd(q, qd)?;
        check_finite("current", &current)?;
        check_len("xi", self.n_dof(), out.len())?;
        let t = Terms {
            inertia: false,
            coriolis: true,
            drag: true,
            gravity: true,
        };
        let pose = ChainPose::new(&self.bodies, q);
        self.evaluate(&pose, qd, None, current, t, out);
        Ok(())
    }

    /// Inverse dynamics: the `tau` that produces `qdd` in state `(q, qd)` under
    /// `dist`, i.e. `tau = M q'' + C q' + D q' + G - Q_ext` (Eq. 21) with `Q_ext`
    /// the vehicle wrench as a generalised force. Body by body, O(n^2), without
    /// forming `M`; allocation-free.
    pub fn inverse_dynamics(
        &self,
        q: &[f64],
        qd: &[f64],
        qdd: &[f64],
        dist: &Disturbances,
        tau: &mut [f64],
    ) -> Result<()> {
        self.inverse_dynamics_with(None, q, qd, qdd, dist, tau)
    }

    /// The body poses of `q` (unchecked: the evaluations that take them check
    /// `q`).
    pub(crate) fn pose(&self, q: &[f64]) -> ChainPose {
        ChainPose::new(&self.bodies, q)
    }

    /// [`Self::inverse_dynamics`], with the poses of `q` if the caller has
    /// them (from a model of the same geometry).
    pub(crate) fn inverse_dynamics_with(
        &self,
        pose: Option<&ChainPose>,
        q: &[f64],
        qd: &[f64],
        qdd: &[f64],
        dist: &Disturbances,
        tau: &mut [f64],
    ) -> Result<()> {
        self.check_q_qd(q, qd)?;
        check_len("qdd", self.n_dof(), qdd.len())?;
        check_finite("qdd", qdd)?;
        dist.check()?;
        check_len("tau", self.n_dof(), tau.len())?;
        let t = Terms {
            inertia: true,
            coriolis: true,
            drag: true,
            gravity: true,
        };
        let own;
        let pose = match pose {
            Some(p) => p,
            None => {
                own = ChainPose::new(&self.bodies, q);
                &own
            }
        };
        self.evaluate(pose, qd, Some(qdd), dist.current, t, tau);
        for (t, e) in tau.iter_mut().zip(dist.vehicle_wrench) {
            *t -= e;
        }
        check_finite("tau", tau)
    }
}
