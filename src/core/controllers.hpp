// Control laws the compiled core runs: torques of the pinned model from (t, phase, q, v). Passive
// is no law at all (nullptr): no torque and no call per stage, as on the Python path.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include <pinocchio/algorithm/aba.hpp>
#include <pinocchio/algorithm/center-of-mass.hpp>
#include <pinocchio/algorithm/energy.hpp>

#include "robot.hpp"

namespace pbc {

// What a law remembers during one robot's walk (kept by the walker, filled by Law::on_impact):
// a replanning law's measured start state of each step of its plan (empty: not measured).
struct LawMemory {
  std::vector<VectorXd> x0;
};

struct Phase {
  int contact = 0, step = 0, robot = 0;
  double t_step = 0;                  // time since the step began [s]
  const LawMemory *memory = nullptr;  // this robot's memory
};

class Law {
 public:
  virtual ~Law() = default;
  // Joint torques into tau (unmasked). A singular law writes NaN and says why in `why` (once).
  virtual void torque(double t, const Phase &ph, const VectorXd &q, const VectorXd &v, const Robot &r, Work &w, VectorXd &tau,
                      std::string &why) const = 0;
  // After a touchdown that began step `step` with the post-impact paper-coordinate state x_post.
  virtual void on_impact(int /*step*/, const VectorXd & /*x_post*/, LawMemory & /*memory*/) const {}

  // The touchdown window (Controller.touchdown_window): per step of a plan, the earliest time into
  // the step at which a touchdown counts [s] (inf: never; NaN: none, the spec's guard); steps
  // beyond the table use its last entry. Empty: the law has no window.
  std::vector<double> windows;
  bool windowed() const { return !windows.empty(); }
  double touchdown_window(int step) const { return windows[std::min<size_t>(static_cast<size_t>(step), windows.size() - 1)]; }
};

// Asano & Luo's VPDW with energy tracking (controllers/vpdw.py): the hip follows the quintic of
// Eqs. 34-35 through Eqs. 37-39, the ankle sets the energy rate (Eqs. 40, 46, 47); `coupled` solves
// both conditions together. Parameters per robot of a batch (one row each, or one row for all).
struct VPDWParams {
  double theta_h, t_set, kp, kd, phi, zeta, min_rate, E0;
  bool coupled;
  double coef[4];  // a5, a4, a3, a0
};

class VPDWLaw : public Law {
 public:
  std::vector<VPDWParams> params;
  std::vector<MatrixXd> B;   // per contact: joint torques = B u, u = (ankle, hip)
  std::vector<VectorXd> cH;  // per contact: theta_H = cH q + cH0
  std::vector<double> cH0;
  double Mg = 0;  // total mass x gravity [N]

  void torque(double, const Phase &ph, const VectorXd &q, const VectorXd &v, const Robot &r, Work &w, VectorXd &tau,
              std::string &why) const override {
    const VPDWParams &p = params[params.size() > 1 ? ph.robot : 0];
    const int c = ph.contact;
    const Contact &cm = r.contacts[c];
    pinocchio::Data &d = w.data[c];
    const int n = static_cast<int>(q.size());
    const VectorXd zero = VectorXd::Zero(n);
    // ABA in the world convention, then M^-1 from its passes (both instantiated in libpinocchio)
    const VectorXd Minv_h = -pinocchio::aba(cm.model, d, CRef(q), CRef(v), CRef(zero), pinocchio::Convention::WORLD);
    pinocchio::computeMinverse(cm.model, d);
    MatrixXd Minv = d.Minv;
    Minv.triangularView<Eigen::StrictlyLower>() = Minv.transpose().triangularView<Eigen::StrictlyLower>();
    pinocchio::centerOfMass(cm.model, d, CRef(q), CRef(v));
    const double xg = d.com[0][0], dxg = d.vcom[0][0];
    const MatrixXd &Bc = B[c];
    const VectorXd &ch = cH[c];
    const Eigen::Vector2d cMB = (ch.transpose() * (Minv * Bc)).transpose();
    const double theta_H = ch.dot(q) + cH0[c], dtheta_H = ch.dot(v);
    double hd = p.theta_h, dhd = 0, ddhd = 0;
    const double s = ph.t_step;
    if (s < p.t_set) {
      const double a5 = p.coef[0], a4 = p.coef[1], a3 = p.coef[2], a0 = p.coef[3];
      hd = a5 * std::pow(s, 5) + a4 * std::pow(s, 4) + a3 * std::pow(s, 3) + a0;
      dhd = 5 * a5 * std::pow(s, 4) + 4 * a4 * std::pow(s, 3) + 3 * a3 * std::pow(s, 2);
      ddhd = 20 * a5 * std::pow(s, 3) + 12 * a4 * std::pow(s, 2) + 6 * a3 * s;
    }
    const double ubar = ddhd + p.kd * (dhd - dtheta_H) + p.kp * (hd - theta_H);
    const double slope = Mg * std::tan(p.phi);
    double power = slope * dxg;
    if (p.zeta > 0) {
      const double E = pinocchio::computeKineticEnergy(cm.model, d, CRef(q), CRef(v)) + pinocchio::computePotentialEnergy(cm.model, d, CRef(q));
      power -= p.zeta * (E - (p.E0 + slope * xg));
    }
    const double rate1 = v.dot(Bc.col(0)), rateH = v.dot(Bc.col(1));
    const double target = ubar + ch.dot(Minv_h);
    Eigen::Vector2d u;
    char buf[160];
    if (p.coupled) {
      const double det = rate1 * cMB[1] - rateH * cMB[0];
      if (std::abs(det) < p.min_rate * std::abs(cMB[1])) {
        std::snprintf(buf, sizeof buf, "%.3g", rate1);
        return fail(tau, why, std::string("vpdw: θ̇1 = ") + buf + " rad/s: the coupled VPDW law is singular");
      }
      u << (power * cMB[1] - rateH * target) / det, (rate1 * target - power * cMB[0]) / det;
    } else {
      const double u2 = target / cMB[1];  // Eq. 38
      if (std::abs(rate1) < p.min_rate) {
        std::snprintf(buf, sizeof buf, "%.3g", rate1);
        return fail(tau, why, std::string("vpdw: θ̇1 = ") + buf + " rad/s: Eq. 40 divides by θ̇1 (singular)");
      }
      u << (power - rateH * u2) / rate1, u2;  // Eqs. 40 / 47
    }
    tau = Bc * u;
  }

 private:
  static void fail(VectorXd &tau, std::string &why, const std::string &msg) {
    if (why.empty()) why = msg;
    tau.setConstant(NAN);
  }
};

}  // namespace pbc
