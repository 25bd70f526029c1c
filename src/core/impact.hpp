// Touchdown: the inelastic no-slip impulse at the touching contact on the extended model (as
// pinbiped/impact.py): KKT [[M, -J^T], [J, 0]] [v+, L] = [M v-, 0] with Pinocchio's CRBA and the
// touching frame's translational (x, z) Jacobian, then the relabelling to the new pinned model.
#pragma once

#include <Eigen/LU>
#include <pinocchio/algorithm/crba.hpp>
#include <pinocchio/algorithm/frames.hpp>
#include <pinocchio/algorithm/jacobian.hpp>

#include "robot.hpp"

namespace pbc {

constexpr double LIFTOFF_TOL = 1e-9;  // [m/s], as pinbiped.impact

struct ImpactOut {
  VectorXd q_post, v_post;
  double impulse_x = 0, impulse_z = 0, energy_lost = 0, liftoff = 0, step_x = 0, step_z = 0;
  bool valid = true;
};

inline ImpactOut impact(const Robot &r, Work &w, int c, int c_new, const VectorXd &q, const VectorXd &v) {
  const Contact &cm = r.contacts[c];
  const pinocchio::Model &model = cm.ext;
  pinocchio::Data &data = w.ext[c];
  const int n = model.nv;
  VectorXd qe(n), ve(n);
  qe << 0.0, 0.0, q;
  ve << 0.0, 0.0, v;
  pinocchio::crba(model, data, CRef(qe));
  MatrixXd M = data.M;
  M.triangularView<Eigen::StrictlyLower>() = M.transpose().triangularView<Eigen::StrictlyLower>();
  pinocchio::computeJointJacobians(model, data, CRef(qe));
  pinocchio::updateFramePlacements(model, data);
  const auto fid = static_cast<pinocchio::FrameIndex>(cm.ext_frame[c_new]);
  pinocchio::Data::Matrix6x J6 = pinocchio::Data::Matrix6x::Zero(6, n);
  pinocchio::getFrameJacobian(model, data, fid, pinocchio::LOCAL_WORLD_ALIGNED, J6);
  MatrixXd K = MatrixXd::Zero(n + 2, n + 2);
  K.topLeftCorner(n, n) = M;
  K.block(0, n, n, 1) = -J6.row(0).transpose();
  K.block(0, n + 1, n, 1) = -J6.row(2).transpose();
  K.block(n, 0, 1, n) = J6.row(0);
  K.block(n + 1, 0, 1, n) = J6.row(2);
  VectorXd rhs = VectorXd::Zero(n + 2);
  rhs.head(n) = M * ve;
  const VectorXd sol = K.partialPivLu().solve(rhs);
  const VectorXd vp = sol.head(n);
  ImpactOut out;
  out.impulse_x = sol[n];
  out.impulse_z = sol[n + 1];
  out.energy_lost = 0.5 * (ve.dot(M * ve) - vp.dot(M * vp));
  out.liftoff = vp[1];
  out.step_x = data.oMf[fid].translation()[0];
  out.step_z = data.oMf[fid].translation()[2];
  out.valid = !(out.liftoff < -LIFTOFF_TOL) && out.impulse_z > 0;
  r.relabel(c, c_new, q, vp.tail(n - 2), out.q_post, out.v_post);
  return out;
}

}  // namespace pbc
