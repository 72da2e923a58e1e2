//! The schemes' conflict against a dense computation, and their names.

use super::*;

#[test]
fn the_conflict_outside_the_damped_region_is_that_of_the_normalised_restricted_task() {
    // Random J_p (m x n) and weights for (m, u) = (3, 6), (3, 4), (6, 4):
    // the conflict that dexterous-strict reports without damping (the
    // pencil of the primary Gram matrix) equals sqrt(lambda_min) of
    // G' = D Jh_s W^-1 Jh_s^T D formed densely from P = I - J^# J_p.
    use nalgebra::{DMatrix, DVector};
    let mut state = 0x2545_f491_4f6c_dd1du64;
    let mut uniform = |lo: f64, hi: f64| {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        lo + (hi - lo) * ((state >> 11) as f64 / (1u64 << 53) as f64)
    };
    let mut checked = 0;
    for case in 0..600 {
        let (m, u, n) = [(3, 6, 10), (3, 4, 8), (6, 4, 10)][case % 3];
        let j = DMatrix::from_fn(m, n, |_, _| uniform(-1.0, 1.0));
        let w: Vec<f64> = (0..n).map(|_| 10f64.powf(uniform(-2.0, 0.5))).collect();
        let mut ws = SchemeWorkspace::new(m, u, n, &w, 1e-14).unwrap();
        let settings = SchemeSettings {
            scheme: Scheme::DexterousStrict,
            lambda: 1.0,
            pinv_rtol: 1e-14,
            damping_eps: 0.1,
            damping_max: 0.1,
            switch_width: 0.05,
        };
        let (xp, xs, grad) = (vec![0.1; m], vec![0.05; u], vec![0.0; n]);
        let mut qdot = vec![0.0; n];
        let o = ws.solve(
            &settings,
            &SchemeInput {
                jp: j.as_slice(),
                xp: &xp,
                xs: &xs,
                grad: &grad,
                k: 0.0,
                gamma: 0.0,
            },
            &mut qdot,
        );
        if o.damping != 0.0 {
            continue;
        }
        let wm = DMatrix::from_diagonal(&DVector::from_vec(w.clone()));
        let gp = &j * &wm * j.transpose();
        let p = DMatrix::identity(n, n) - &wm * j.transpose() * gp.try_inverse().unwrap() * &j;
        let jh = p.rows(0, u).into_owned();
        let d = DMatrix::from_fn(u, u, |r, c| if r == c { 1.0 / w[r].sqrt() } else { 0.0 });
        let gs = &d * &jh * &wm * jh.transpose() * &d;
        let lmin = gs.symmetric_eigen().eigenvalues.min();
        let want = lmin.max(0.0).sqrt();
        assert!(
            (o.conflict - want).abs() <= 1e-10,
            "case {case} ({m}, {u}): {} vs {want}",
            o.conflict
        );
        checked += 1;
    }
    assert!(checked > 300, "{checked}");
}

#[test]
fn names_round_trip_and_unknown_names_are_refused_with_the_list() {
    for (i, s) in Scheme::ALL.iter().copied().enumerate() {
        assert_eq!(s as usize, i);
        assert_eq!(Scheme::from_index(i as u32), Some(s));
        assert_eq!(s.c_name().to_str(), Ok(s.name()));
        assert_eq!(s.name().parse::<Scheme>().ok(), Some(s));
    }
    assert_eq!(Scheme::from_index(6), None);
    let e = "dexterous-loose".parse::<Scheme>().unwrap_err();
    let text = e.to_string();
    assert!(text.contains("`dexterous-loose`"), "{text}");
    for name in Scheme::NAMES {
        assert!(text.contains(name), "{text} lacks {name}");
    }
}
