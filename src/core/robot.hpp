// A biped as the compiled core sees it: per contact the pinned and extended Pinocchio models and the
// affine maps pinbiped's Python side derived from them (planar points, relabelling, view), and the
// spec's guard. Read-only while robots walk; each thread takes a Work of Pinocchio data from the
// robot's spares (Robot::take) and gives it back.
#pragma once

#include <cmath>
#include <memory>
#include <mutex>
#include <vector>

#include <Eigen/Core>
#include <pinocchio/algorithm/aba.hpp>
#include <pinocchio/algorithm/cholesky.hpp>
#include <pinocchio/algorithm/crba.hpp>
#include <pinocchio/algorithm/rnea.hpp>
#include <pinocchio/multibody/data.hpp>
#include <pinocchio/multibody/model.hpp>

namespace pbc {

using Eigen::MatrixXd;
using Eigen::VectorXd;
// The argument type of libpinocchio's explicit instantiations (PINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION):
// an algorithm called with it links to the library's compiled copy instead of being re-instantiated
// here (bench_install.py: the compile went from minutes to seconds).
using CRef = Eigen::Ref<const VectorXd>;

// Scratch vectors of the point maps (one per thread: the hot loop allocates nothing).
struct PointWork {
  VectorXd psi, cs, sn, rate;
};

// World (x, z) of frames of a planar fixed-base model: psi = P q + c, x = A cos psi + B sin psi,
// z = B cos psi - A sin psi (rows: the other contacts, then the fall frame if any).
struct Points {
  MatrixXd P, A, B;
  VectorXd c;

  void angles(const Eigen::Ref<const VectorXd> &q, PointWork &s) const {
    s.psi.noalias() = P * q;
    s.psi += c;
    s.cs = s.psi.array().cos().matrix();
    s.sn = s.psi.array().sin().matrix();
  }

  void positions(const Eigen::Ref<const VectorXd> &q, VectorXd &x, VectorXd &z, PointWork &s) const {
    angles(q, s);
    x.noalias() = A * s.cs;
    x.noalias() += B * s.sn;
    z.noalias() = B * s.cs;
    z.noalias() -= A * s.sn;
  }

  // heights and vertical rates
  void rates(const Eigen::Ref<const VectorXd> &q, const Eigen::Ref<const VectorXd> &v, VectorXd &z, VectorXd &dz, PointWork &s) const {
    angles(q, s);
    s.rate.noalias() = P * v;
    z.noalias() = B * s.cs;
    z.noalias() -= A * s.sn;
    s.cs.array() *= s.rate.array();  // cos psi * rate, then sin psi * rate
    s.sn.array() *= s.rate.array();
    dz.noalias() = -(A * s.cs);
    dz.noalias() -= B * s.sn;
  }
};

// How a pinned model's forward dynamics is evaluated: Pinocchio's CRBA (local or world convention)
// and nonlinear effects, then its sparse Cholesky of M; or its ABA (local or world convention).
// The same accelerations to rounding; pinbiped.core picks one per robot by its size, from
// benchmarks/bench_dynamics.py (CRBA_LOCAL up to nv = 8, ABA_WORLD from 9).
enum Dynamics { CRBA_LOCAL = 0, CRBA_WORLD = 1, ABA_LOCAL = 2, ABA_WORLD = 3 };

inline void forward_dynamics(const pinocchio::Model &model, pinocchio::Data &data, const Eigen::Ref<const VectorXd> &q,
                             const Eigen::Ref<const VectorXd> &v, const VectorXd &tau, Eigen::Ref<VectorXd> a, int how = CRBA_LOCAL) {
  if (how >= ABA_LOCAL) {
    a = pinocchio::aba(model, data, q, v, CRef(tau), how == ABA_WORLD ? pinocchio::Convention::WORLD : pinocchio::Convention::LOCAL);
    return;
  }
  pinocchio::crba(model, data, q, how == CRBA_WORLD ? pinocchio::Convention::WORLD : pinocchio::Convention::LOCAL);
  pinocchio::nonLinearEffects(model, data, q, v);
  pinocchio::cholesky::decompose(model, data);
  a.noalias() = tau - data.nle;
  pinocchio::cholesky::solve(model, data, a);
}

struct Contact {
  pinocchio::Model model, ext;
  Points points;
  MatrixXd link_P, joint_D, view_P;
  VectorXd link_c, view_c, actuated;
  std::vector<int> others;
  std::vector<int> ext_frame;  // the extended model's frame id of each contact (by contact index)
  bool all_actuated = true;
  int dynamics = CRBA_LOCAL;  // a Dynamics: how the flow evaluates this model
};

struct Guard {
  double min_step_length = 0, min_step_time = 0, max_step_time = INFINITY, fall_height = -INFINITY;
  bool behind_fall = false, has_fall = false;
};

struct Work;

struct Robot {
  std::vector<Contact> contacts;
  Guard guard;
  int nq = 0;
  int no() const { return static_cast<int>(contacts.size()) - 1; }

  // A thread's Work, kept between calls (a Work is four pinocchio::Data: building them cost a
  // 1-step walk ~140 us); taken and given back under a lock, so calls may overlap.
  std::unique_ptr<Work> take() const;
  void give(std::unique_ptr<Work> w) const;
  void forget_works() { spare_.clear(); }  // the contacts changed

  // Angle(s) to [-pi, pi), as numpy's (a + pi) % 2pi - pi.
  static double wrap(double a) {
    const double two_pi = 2.0 * M_PI;
    double r = std::fmod(a + M_PI, two_pi);
    if (r != 0.0 && r < 0.0) r += two_pi;
    return r - M_PI;
  }

  // (q, v) pinned at c_from expressed in the model pinned at c_to.
  void relabel(int c_from, int c_to, const VectorXd &q, const VectorXd &v, VectorXd &q_new, VectorXd &v_new) const {
    const Contact &a = contacts[c_from], &b = contacts[c_to];
    const VectorXd pitches = a.link_P * q + a.link_c;
    q_new = b.joint_D * (pitches - b.link_c);
    for (Eigen::Index i = 0; i < q_new.size(); ++i) q_new[i] = wrap(q_new[i]);
    v_new = b.joint_D * (a.link_P * v);
  }

  // Paper coordinates [angles, rates] of a pinned state.
  VectorXd to_view(int c, const VectorXd &q, const VectorXd &v) const {
    VectorXd x(contacts[c].view_P.rows() * 2);
    view(c, q, v, x);
    return x;
  }

  // the same into x (sized 2 x the view's angles: a stack vector on a law's hot path)
  template <class Out>
  void view(int c, const VectorXd &q, const VectorXd &v, Out &x) const {
    const Contact &cm = contacts[c];
    const Eigen::Index k = cm.view_P.rows();
    x.head(k).noalias() = cm.view_P * q;
    x.head(k) += cm.view_c;
    x.tail(k).noalias() = cm.view_P * v;
  }

 private:
  mutable std::mutex lock_;
  mutable std::vector<std::unique_ptr<Work>> spare_;
};

// One thread's Pinocchio work data, per contact.
struct Work {
  std::vector<pinocchio::Data> data, ext;
  explicit Work(const Robot &r) {
    for (const Contact &c : r.contacts) {
      data.emplace_back(c.model);
      ext.emplace_back(c.ext);
    }
  }
};

inline std::unique_ptr<Work> Robot::take() const {
  {
    std::lock_guard<std::mutex> g(lock_);
    if (!spare_.empty()) {
      std::unique_ptr<Work> w = std::move(spare_.back());
      spare_.pop_back();
      return w;
    }
  }
  return std::make_unique<Work>(*this);
}

inline void Robot::give(std::unique_ptr<Work> w) const {
  std::lock_guard<std::mutex> g(lock_);
  spare_.push_back(std::move(w));
}

}  // namespace pbc
