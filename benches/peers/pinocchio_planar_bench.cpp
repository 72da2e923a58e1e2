// Pinocchio (Carpentier et al. 2019) on the planar URVM of Eq. (21) at 3..24
// links, for the peers' table of BENCHMARKS.md: crba, medians of batches of
// 100 cold calls cycling through the configurations written by
// `cargo run --example planar_mass_matrix_states -- --out FILE`, with
// Pinocchio's M at each configuration held to urvm's in the same file.
//
// Built and run by benches/peers.py: `pinocchio_planar_bench FILE`. With
// `--golden OUT` it also writes, per system, the bodies as read and
// Pinocchio's M (in urvm's coordinates, row by row) at the first 2
// configurations to OUT (tests/data/pinocchio_planar_mass_matrix.txt, which
// tests/planar_crba_pinocchio.rs holds urvm to without Pinocchio), in the
// input's format. Per system
// the chain is a JointModelPlanar root (the vehicle: x, y, yaw; its q =
// [x, y, cos psi, sin psi], its v = [u, v, r] in the vehicle's frame) and one
// JointModelRZ per link, the joint of link b placed at the lever of body b - 1
// along that body's x axis; each body's Inertia (mass, centre of mass, inertia
// about z at the centre of mass) is read off urvm's body-frame 3x3 inertia at
// the frame origin, [[m, 0, -m c_y], [0, m, m c_x], [-m c_y, m c_x, I_z + m
// |c|^2]] (the file's inertias are rigid: no added mass). urvm's coordinates
// give the vehicle's velocity in the WORLD frame, q' = T v with T =
// blockdiag(R(psi), 1, I), so urvm's M is T^-T M_pin T^-1 = T M_pin T^T (T
// orthogonal); that is what is compared, Pinocchio's own crba is what is
// timed, in both of its conventions (LOCAL, its default, and WORLD).
#include <pinocchio/algorithm/crba.hpp>
#include <pinocchio/multibody.hpp>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <fstream>
#include <iostream>
#include <string>
#include <vector>

#include "bench_common.hpp"

int main(int argc, char** argv) {
  if (argc != 2 && (argc != 4 || std::string(argv[2]) != "--golden")) {
    std::cerr << "usage: pinocchio_planar_bench FILE [--golden OUT]\n";
    return 2;
  }
  std::ifstream in(argv[1]);
  std::ofstream golden;
  if (argc == 4) {
    golden.open(argv[3]);
    golden.precision(17);
  }
  const int golden_states = 2;
  std::string word;
  while (in >> word) {
    if (word != "system") {
      std::cerr << "expected `system`, read `" << word << "`\n";
      return 1;
    }
    int nl = 0;
    in >> nl;
    pinocchio::Model model;
    pinocchio::JointIndex parent = 0;
    double lever = 0.0;
    if (golden.is_open()) golden << "system " << nl << "\n";
    for (int b = 0; b <= nl; ++b) {
      double next_lever;
      Eigen::Matrix3d i3;
      in >> next_lever;
      for (int r = 0; r < 3; ++r)
        for (int c = 0; c < 3; ++c) in >> i3(r, c);
      if (golden.is_open()) {
        golden << next_lever;
        for (int r = 0; r < 3; ++r)
          for (int c = 0; c < 3; ++c) golden << " " << i3(r, c);
        golden << "\n";
      }
      const double m = i3(0, 0);
      if (i3(1, 1) != m || i3(0, 1) != 0.0) {
        std::cerr << "body " << b << ": not a rigid planar inertia\n";
        return 1;
      }
      const double cx = i3(1, 2) / m, cy = -i3(0, 2) / m;
      const double iz = i3(2, 2) - m * (cx * cx + cy * cy);
      const std::string name = "j" + std::to_string(b);
      if (b == 0) {
        parent = model.addJoint(parent, pinocchio::JointModelPlanar(), pinocchio::SE3::Identity(), name);
      } else {
        pinocchio::SE3 placement(Eigen::Matrix3d::Identity(), Eigen::Vector3d(lever, 0.0, 0.0));
        parent = model.addJoint(parent, pinocchio::JointModelRZ(), placement, name);
      }
      model.appendBodyToJoint(
          parent,
          pinocchio::Inertia(m, Eigen::Vector3d(cx, cy, 0.0), Eigen::Matrix3d::Identity() * iz),
          pinocchio::SE3::Identity());
      lever = next_lever;
    }
    pinocchio::Data data(model);
    int count = 0, nv = 0;
    in >> word >> count >> nv;
    if (word != "states" || model.nv != nv) {
      std::cerr << "nv " << model.nv << " vs " << nv << "\n";
      return 1;
    }
    std::vector<Eigen::VectorXd> qs;
    std::vector<Eigen::MatrixXd> ms;
    std::vector<double> yaws;
    for (int s = 0; s < count; ++s) {
      Eigen::VectorXd qu(nv), q(model.nq);
      Eigen::MatrixXd m(nv, nv);
      for (int i = 0; i < nv; ++i) in >> qu[i];
      for (int i = 0; i < nv; ++i)
        for (int j = 0; j < nv; ++j) in >> m(i, j);
      q << qu[0], qu[1], std::cos(qu[2]), std::sin(qu[2]), qu.tail(nv - 3);
      qs.push_back(q);
      ms.push_back(m);
      yaws.push_back(qu[2]);
    }
    double err = 0.0;
    if (golden.is_open()) golden << "states " << std::min(count, golden_states) << " " << nv << "\n";
    for (int s = 0; s < count; ++s) {
      pinocchio::crba(model, data, qs[s]);
      data.M.triangularView<Eigen::StrictlyLower>() = data.M.transpose().triangularView<Eigen::StrictlyLower>();
      Eigen::MatrixXd t = Eigen::MatrixXd::Identity(nv, nv);
      const double c = std::cos(yaws[s]), sn = std::sin(yaws[s]);
      t.topLeftCorner<2, 2>() << c, -sn, sn, c;
      const Eigen::MatrixXd mu = t * data.M * t.transpose();
      err = std::max(err, (mu - ms[s]).cwiseAbs().maxCoeff() / ms[s].cwiseAbs().maxCoeff());
      if (golden.is_open() && s < golden_states) {
        golden << qs[s][0] << " " << qs[s][1] << " " << yaws[s];
        for (int i = 4; i < model.nq; ++i) golden << " " << qs[s][i];
        for (int i = 0; i < nv; ++i)
          for (int j = 0; j < nv; ++j) golden << " " << mu(i, j);
        golden << "\n";
      }
    }
    volatile double sink = 0.0;
    const size_t n = qs.size();
    const double t_local = batches(n, [&](size_t i) {
      pinocchio::crba(model, data, qs[i], pinocchio::Convention::LOCAL);
      sink = sink + data.M(0, nv - 1);
    });
    const double t_world = batches(n, [&](size_t i) {
      pinocchio::crba(model, data, qs[i], pinocchio::Convention::WORLD);
      sink = sink + data.M(0, nv - 1);
    });
    std::cout << "pinocchio planar_crba_rel_err_" << nl << " " << err << "\n";
    std::cout << "pinocchio planar_crba_local_ns_" << nl << " " << t_local << "\n";
    std::cout << "pinocchio planar_crba_world_ns_" << nl << " " << t_world << "\n";
  }
  return 0;
}
