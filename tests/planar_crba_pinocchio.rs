//! The planar URVM's mass matrix of Eq. (21) held to Pinocchio's: `M(q)` by
//! Pinocchio's `crba` (Carpentier et al. 2019) on the same chains (a
//! `JointModelPlanar` root for the vehicle, one `JointModelRZ` per link, the
//! case study's bodies generalised to 3, 6, 12, 18 and 24 links, rigid only),
//! converted to urvm's coordinates (the vehicle's velocity in the WORLD
//! frame), at 2 seeded configurations per chain:
//! tests/data/pinocchio_planar_mass_matrix.txt, written by
//! `UPDATE_PINOCCHIO_DATA=1 benches/peers.py --pinocchio PREFIX`
//! (benches/peers/pinocchio_planar_bench.cpp). Both of urvm's paths, the
//! composite-rigid-body algorithm and the Jacobian-assembled `M`, are held to
//! it; the file's bodies are checked to be exactly the ones urvm builds.

use nalgebra::DMatrix;
use urvm::planar::dynamics::crba::composite_mass_matrix;
use urvm::planar::dynamics::{DynamicsParams, UrvmDynamics};
use urvm::PlanarModel;

const DATA: &str = include_str!("data/pinocchio_planar_mass_matrix.txt");

/// Pinocchio's M against urvm's, relative to the largest entry: the rounding
/// of two O(n^2) passes over lever arms up to 25 m.
const TOL: f64 = 1e-12;

struct Words<'a>(std::str::SplitWhitespace<'a>);

impl Words<'_> {
    fn word(&mut self) -> &str {
        self.0.next().expect("the file ends early")
    }
    fn num(&mut self) -> f64 {
        self.word().parse().expect("a number")
    }
    fn count(&mut self) -> usize {
        self.word().parse().expect("a count")
    }
}

#[test]
fn planar_mass_matrix_equals_pinocchios_crba_from_3_to_24_links() {
    let mut w = Words(DATA.split_whitespace());
    let mut systems = Vec::new();
    while let Some(word) = w.0.next() {
        assert_eq!(word, "system");
        let nl = w.count();
        let model = PlanarModel::new(1.0, &vec![1.0; nl]).unwrap();
        let d = UrvmDynamics::new(&model, DynamicsParams::for_model(&model).rigid_body()).unwrap();
        for b in 0..=nl {
            let lever = w.num();
            let expected = if b == 0 {
                model.r()
            } else {
                model.links()[b - 1]
            };
            assert_eq!(lever, expected, "{nl} links: lever of body {b}");
            let i = d.body_inertia(b);
            for r in 0..3 {
                for c in 0..3 {
                    assert_eq!(w.num(), i[(r, c)], "{nl} links: inertia of body {b}");
                }
            }
        }
        assert_eq!(w.word(), "states");
        let (count, nv) = (w.count(), w.count());
        assert_eq!(nv, model.n_dof());
        let (mut crba, mut assembled) = (DMatrix::zeros(nv, nv), DMatrix::zeros(nv, nv));
        for s in 0..count {
            let q: Vec<f64> = (0..nv).map(|_| w.num()).collect();
            let pin = DMatrix::from_row_iterator(nv, nv, (0..nv * nv).map(|_| w.num()));
            composite_mass_matrix(&d, &q, &mut crba).unwrap();
            d.mass_matrix(&q, &mut assembled).unwrap();
            let scale = pin.amax();
            let (e1, e2) = ((&crba - &pin).amax(), (&assembled - &pin).amax());
            assert!(
                e1 <= TOL * scale && e2 <= TOL * scale,
                "{nl} links, state {s}: |M_crba - M_pin| = {e1:e}, |M - M_pin| = {e2:e} (scale {scale:e})"
            );
        }
        systems.push(nl);
    }
    assert_eq!(systems, [3, 6, 12, 18, 24]);
}
