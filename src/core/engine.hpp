// One robot's hybrid walk, the steps of pinbiped/hybrid/engine.py for one column: integrate (with
// step-size control and non-finite checks), the touchdown guard (crossing ahead of the stance point,
// located to tolerance on the dense output or the RK4 step), the touchdown reset (impact + relabel),
// commit, and the fall guard. Results are rows of numbers; Python builds the records and messages.
#pragma once

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "controllers.hpp"
#include "dop853.hpp"
#include "impact.hpp"
#include "robot.hpp"

namespace pbc {

constexpr double HEIGHT_TOL = 1e-12;  // [m], as pinbiped.hybrid.guards

enum Status { OK = 0, FELL = 1, INVALID_IMPACT = 2, ERROR = 3 };
// why a run ended (Python formats the message from `why` and the values)
enum Why { COMPLETED = 0, T_MAX = 1, NON_FINITE = 2, UNDERFLOW = 3, BEHIND = 4, INVALID = 5, LOW = 6, LATE = 7 };

struct Options {
  bool adaptive = true, record = true;
  double dt = 2e-3, rtol = 1e-11, atol = 1e-11, max_step = INFINITY, t_max = INFINITY;
  int steps = 10;
};

struct Result {
  std::vector<double> samples;  // rows: t, q, v, tau, contact, step, stance_x
  std::vector<double> events;   // rows: see Walker::touchdown
  int status = OK, why = COMPLETED, n_samples = 0, n_events = 0;
  long evals = 0;  // dynamics evaluations (the flow's), for the benchmarks' floor
  double val[3] = {0, 0, 0};
  std::string law_why;
};

class Walker {
 public:
  Walker(const Robot &r, Work &w, const Tableau &m, const Law *law, const Options &o, const VectorXd &x0, int contact, int robot)
      : r_(r), w_(w), m_(m), law_(law), o_(o), n_(r.nq), robot_(robot), contact_(contact), X_(x0) {
    K_.resize(2 * n_, m.adaptive ? m.stages() + 1 : m.stages());
    h_ = m.adaptive ? std::min(1e-2, o.max_step) : o.dt;
    tau_.resize(n_);
    q_.resize(n_);
    v_.resize(n_);
  }

  Result run() {
    heights(contact_, X_, Xprev_, Zprev_, fz_);
    sample(0.0, X_);
    while (active_) advance();
    if (!o_.record) {
      const double *last = &res_.samples[(res_.n_samples - 1) * row()];
      bool same = last[0] == t_;
      for (int i = 0; same && i < 2 * n_; ++i) same = last[1 + i] == X_[i];
      if (!same) sample(t_, X_);
    }
    return std::move(res_);
  }

 private:
  const Robot &r_;
  Work &w_;
  const Tableau &m_;
  const Law *law_;
  const Options &o_;
  const int n_, robot_;
  int contact_, step_ = 0;
  VectorXd X_, Xprev_, Zprev_, K0_, tau_, q_, v_;
  // per-step work: the hot loop allocates nothing
  VectorXd Xc_, Xn_, xs_, zs_, stage_;
  mutable VectorXd px_, pz_, gz_, gdz_;
  mutable PointWork pw_;
  ErrorWork ew_;
  double fz_ = INFINITY;
  double t_ = 0, t_start_ = 0, stance_x_ = 0, h_;
  bool k0_ok_ = false, rejected_ = false, active_ = true;
  MatrixXd K_;
  Result res_;
  LawMemory memory_;

  int row() const { return 3 * n_ + 4; }

  void finish(int status, int why, double a = 0, double b = 0, double c = 0) {
    active_ = false;
    res_.status = status;
    res_.why = why;
    res_.val[0] = a, res_.val[1] = b, res_.val[2] = c;
  }

  // the applied torque (masked by the stance model's actuation), or zero without a law
  void torque(double tt, const VectorXd &x, VectorXd &tau) {
    if (law_ == nullptr) {
      tau.setZero();
      return;
    }
    q_ = x.head(n_);
    v_ = x.tail(n_);
    Phase ph{contact_, step_, robot_, tt - t_start_, &memory_};
    law_->torque(tt, ph, q_, v_, r_, w_, tau, res_.law_why);
    const Contact &cm = r_.contacts[contact_];
    if (!cm.all_actuated) tau.array() *= cm.actuated.array();
  }

  // the flow: dx/dt of the current phase
  void flow(double tt, const VectorXd &x, Eigen::Ref<VectorXd> out) {
    torque(tt, x, tau_);
    const Contact &cm = r_.contacts[contact_];
    out.head(n_) = x.tail(n_);
    ++res_.evals;
    forward_dynamics(cm.model, w_.data[contact_], x.head(n_), x.tail(n_), tau_, out.tail(n_), cm.dynamics);
  }

  void sample(double tt, const VectorXd &x) {
    VectorXd &tau = tau_;  // the flow's torque buffer (a sample is never taken inside the flow)
    torque(tt, x, tau);
    res_.samples.push_back(tt);
    for (int i = 0; i < 2 * n_; ++i) res_.samples.push_back(x[i]);
    for (int i = 0; i < n_; ++i) res_.samples.push_back(tau[i]);
    res_.samples.push_back(contact_);
    res_.samples.push_back(step_);
    res_.samples.push_back(stance_x_);
    ++res_.n_samples;
  }

  void heights(int c, const VectorXd &x, VectorXd &xs, VectorXd &zs, double &fall) const {
    r_.contacts[c].points.positions(x.head(n_), px_, pz_, pw_);
    const int no = r_.no();
    xs = px_.head(no);
    zs = pz_.head(no);
    fall = r_.guard.has_fall ? pz_[no] : INFINITY;
  }

  void guard_rates(const VectorXd &x, int which, double &g, double &dg) const {
    r_.contacts[contact_].points.rates(x.head(n_), x.tail(n_), gz_, gdz_, pw_);
    g = which == r_.no() ? gz_[which] - r_.guard.fall_height : gz_[which];  // row no: the fall frame above its fall height
    dg = gdz_[which];
  }

  double tol() const { return std::max(HEIGHT_TOL, 0.1 * o_.atol); }

  void advance() {
    auto f = [this](double tt, const VectorXd &x, Eigen::Ref<VectorXd> out) { flow(tt, x, out); };
    const double hc = std::min(h_, o_.t_max - t_);
    const double tc = t_;
    Xc_ = X_;
    const VectorXd &Xc = Xc_;
    VectorXd &Xn = Xn_;
    const bool have_k0 = m_.adaptive && k0_ok_;
    if (have_k0) K_.col(0) = K0_;
    rk_step(m_, f, tc, Xc, hc, have_k0, K_, Xn, stage_);
    if (!Xn.allFinite()) {
      finish(ERROR, NON_FINITE, t_);
      return;
    }
    if (m_.adaptive) {
      const double err = error_norm(m_, K_, hc, Xc, Xn, o_.rtol, o_.atol, ew_);
      const bool acc = err <= 1.0;
      double h_new = next_step_size(hc, err, m_.order);
      if (acc && rejected_) h_new = std::min(h_new, hc);
      h_ = std::min(h_new, o_.max_step);
      rejected_ = !acc;
      K0_ = acc ? K_.col(m_.stages()) : K_.col(0);
      k0_ok_ = true;
      if (!acc) {
        if (h_ < 1e-12) finish(ERROR, UNDERFLOW, t_);
        return;
      }
    }
    // touchdown guard: a swing contact crossing the ground ahead of (or, for 'fall', behind) the stance point
    const Guard &g = r_.guard;
    VectorXd &xs = xs_, &zs = zs_;
    double fallz;
    heights(contact_, Xn, xs, zs, fallz);
    const int no = r_.no();
    int which = -1;
    double best = INFINITY;
    for (int k = 0; k < no; ++k) {
      const double zp = Zprev_[k];
      if (!(zp > 0 && zs[k] <= 0)) continue;
      const double xp = Xprev_[k];
      const double x_cross = xp + (xs[k] - xp) * zp / (zp - zs[k]);
      bool ahead = x_cross >= 0.5 * g.min_step_length;
      if (g.behind_fall) ahead = ahead || x_cross <= -0.5 * g.min_step_length;
      if (!ahead) continue;
      const double frac = zp / (zp - zs[k]);
      if (frac < best) best = frac, which = k;
    }
    const double t_new = tc + hc;
    if (which >= 0 ? touchdown(f, tc, Xc, hc, Xn, which) : window_touchdown(f, tc, Xc, hc)) return;
    if (!active_) return;
    // commit the step, then the fall guard
    X_ = Xn;
    t_ = t_new;
    Xprev_.swap(xs_);  // the step's heights become the previous ones (no copy)
    Zprev_.swap(zs_);
    if (fallz < g.fall_height) fall_back(f, tc, Xc, hc, Xn);
    if (o_.record) sample(t_, X_);
    if (fallz < g.fall_height)
      finish(FELL, LOW, fallz, t_);
    else if (t_ - t_start_ > g.max_step_time)
      finish(FELL, LATE, step_ + 1);
    else if (t_ >= o_.t_max)
      finish(OK, T_MAX);
  }

  // The fall frame went below its fall height in this step: back to the crossing, located like a
  // touchdown (guards.FallGuard.locate); a run that started the step below it ends where it is.
  template <class F>
  void fall_back(F &f, double tc, const VectorXd &Xc, double hc, const VectorXd &Xn) {
    const int no = r_.no();
    double g0, dg0;
    guard_rates(Xc, no, g0, dg0);
    if (g0 < 0) return;
    double he;
    locate(f, tc, Xc, hc, Xn, no, X_, he);
    t_ = tc + he;
  }

  // The crossing of guard row `which` inside the step from (tc, Xc) to Xn: on DOP853's dense output
  // or RK4's own step (hybrid.locate).
  template <class F>
  void locate(F &f, double tc, const VectorXd &Xc, double hc, const VectorXd &Xn, int which, VectorXd &Xe, double &he) {
    if (m_.adaptive) {
      MatrixXd Fp;
      dense_output(m_, f, tc, Xc, hc, K_, Xn, Fp);
      locate_dense(Fp, Xc, hc, which, Xe, he);
    } else {
      locate_rk(f, tc, Xc, Xn, hc, which, Xe, he);
    }
  }

  // Locate the crossing of contact `which` and resolve it; true if the step ended there.
  template <class F>
  bool touchdown(F &f, double tc, const VectorXd &Xc, double hc, const VectorXd &Xn, int which) {
    VectorXd Xe;
    double he;
    locate(f, tc, Xc, hc, Xn, which, Xe, he);
    return resolve(Xe, tc + he, which);
  }

  // The earliest time into the current step at which a touchdown counts [s]: the spec's
  // min_step_time, or the law's touchdown window when later (guards.TouchdownGuard.earliest).
  double earliest() const {
    const double w = law_ != nullptr && law_->windowed() ? law_->touchdown_window(step_) : NAN;
    return std::isnan(w) ? r_.guard.min_step_time : std::max(r_.guard.min_step_time, w);
  }

  // The touchdown window opening inside this step (no crossing in it) while a swing contact is at
  // or below the ground ahead of the stance point: that contact touches down at the opening, the
  // state there from the integrator's own step (guards.TouchdownGuard.window_touchdowns). Crossings
  // before the window were scuffing (`earliest`); inf never opens.
  template <class F>
  bool window_touchdown(F &f, double tc, const VectorXd &Xc, double hc) {
    if (law_ == nullptr || !law_->windowed()) return false;
    const double w = law_->touchdown_window(step_);
    const double ts0 = tc - t_start_, ts1 = tc + hc - t_start_;
    if (!(ts0 < w && w <= ts1)) return false;  // (NaN: no window)
    const double hw = w - ts0;
    MatrixXd K = K_;  // column 0: f at (tc, Xc); once per step at most
    VectorXd Xw;
    rk_step(m_, f, tc, Xc, hw, true, K, Xw, stage_);
    r_.contacts[contact_].points.positions(Xw.head(n_), px_, pz_, pw_);
    for (int k = 0; k < r_.no(); ++k)
      if (pz_[k] <= 0 && px_[k] >= r_.guard.min_step_length) return resolve(Xw, tc + hw, k, true);
    return false;
  }

  // Other contact `which` reached the ground at te (state Xe): false if it is no event (scuffing,
  // too early), else the run ends (fall behind, invalid impact) or the step resets (true).
  // at_window: te is the window's opening, and the time into the step is taken as the window itself
  // (te - t_start may round to just below it).
  bool resolve(const VectorXd &Xe, double te, int which, bool at_window = false) {
    VectorXd xe, ze;
    double fe;
    heights(contact_, Xe, xe, ze, fe);
    const double x_c = xe[which];
    const Guard &g = r_.guard;
    const int c_new = r_.contacts[contact_].others[which];
    if (x_c <= -g.min_step_length && g.behind_fall) {
      X_ = Xe;
      t_ = te;
      sample(te, X_);
      finish(FELL, BEHIND, c_new, te);
      return false;
    }
    const double s = at_window ? law_->touchdown_window(step_) : te - t_start_;
    if (x_c < g.min_step_length || s < earliest()) return false;  // scuffing or too early
    X_ = Xe;
    t_ = te;
    if (o_.record) sample(te, X_);
    reset(c_new, te);
    if (active_) heights(contact_, X_, Xprev_, Zprev_, fz_);
    return true;
  }

  // the touchdown reset: impact on the extended model, relabel, bookkeeping
  void reset(int c_new, double te) {
    const int c = contact_;
    q_ = X_.head(n_);
    v_ = X_.tail(n_);
    const VectorXd q = q_, v = v_;
    const ImpactOut imp = impact(r_, w_, c, c_new, q, v);
    if (!imp.valid) {
      finish(INVALID_IMPACT, INVALID, te, imp.liftoff, imp.impulse_z);
      return;
    }
    std::vector<double> &e = res_.events;
    const VectorXd x_pre = r_.to_view(c, q, v), x_post = r_.to_view(c_new, imp.q_post, imp.v_post);
    const double new_x = stance_x_ + imp.step_x;
    e.push_back(te);
    e.push_back(step_);
    e.push_back(c);
    e.push_back(c_new);
    for (const VectorXd *p : {&q, &v, &imp.q_post, &imp.v_post, &x_pre, &x_post})
      for (Eigen::Index i = 0; i < p->size(); ++i) e.push_back((*p)[i]);
    for (double d : {imp.impulse_x, imp.impulse_z, imp.energy_lost, imp.liftoff, imp.step_x, new_x}) e.push_back(d);
    ++res_.n_events;
    X_.head(n_) = imp.q_post;
    X_.tail(n_) = imp.v_post;
    contact_ = c_new;
    ++step_;
    t_start_ = te;
    stance_x_ = new_x;
    k0_ok_ = false;
    if (law_ != nullptr) law_->on_impact(step_, x_post, memory_);
    if (o_.record) sample(te, X_);
    if (step_ >= o_.steps) finish(OK, COMPLETED, o_.steps);
  }

  // Newton on eval(x, g, dg) from x, each iterate kept inside [lo, hi] (bisection where Newton
  // leaves it), until |g| <= tol (hybrid.locate._bracketed_newton); the last iterate.
  template <class E>
  static double bracketed_newton(E &&eval, double x, double lo, double hi, int iterations, double tol) {
    for (int it = 0; it < iterations; ++it) {
      double g, dg;
      eval(x, g, dg);
      if (std::abs(g) <= tol) break;
      if (g > 0)
        lo = x;
      else
        hi = x;
      const double nxt = x - g / (dg != 0 ? dg : -1.0);
      x = (nxt > lo && nxt < hi) ? nxt : 0.5 * (lo + hi);
    }
    return x;
  }

  // Newton on DOP853's continuous extension from the secant guess, bracketed (locate.locate_dense)
  void locate_dense(const MatrixXd &Fp, const VectorXd &X, double h, int which, VectorXd &Xe, double &he) const {
    double g0, g1, dg;
    guard_rates(X, which, g0, dg);
    guard_rates(dense_eval(Fp, X, 1.0), which, g1, dg);
    Xe = X;
    const double x = bracketed_newton(
        [&](double s, double &g, double &ds) {
          Xe = dense_eval(Fp, X, s);
          guard_rates(Xe, which, g, ds);
          ds *= h;
        },
        std::clamp(g0 / (g0 - g1), 0.0, 1.0), 0.0, 1.0, 40, tol());
    he = x * h;
  }

  static double hermite_guess(double g0, double d0, double g1, double d1) {
    double sg = std::clamp(g0 / (g0 - g1), 0.0, 1.0);
    for (int i = 0; i < 8; ++i) {
      const double s2 = sg * sg, s3 = sg * sg * sg;
      const double p = (2 * s3 - 3 * s2 + 1) * g0 + (s3 - 2 * s2 + sg) * d0 + (-2 * s3 + 3 * s2) * g1 + (s3 - s2) * d1;
      const double dp = (6 * s2 - 6 * sg) * g0 + (3 * s2 - 4 * sg + 1) * d0 + (-6 * s2 + 6 * sg) * g1 + (3 * s2 - 2 * sg) * d1;
      sg = std::clamp(sg - p / (dp != 0 ? dp : -1.0), 0.0, 1.0);
    }
    return sg;
  }

  // Newton on the integrator's own step from a cubic Hermite guess (locate.locate_rk)
  template <class F>
  void locate_rk(F &f, double t, const VectorXd &X, const VectorXd &X1, double h_hi, int which, VectorXd &Xe, double &he) {
    double g0, d0, g1, d1;
    guard_rates(X, which, g0, d0);
    guard_rates(X1, which, g1, d1);
    const double sg = hermite_guess(g0, d0 * h_hi, g1, d1 * h_hi);
    MatrixXd K = K_;  // column 0: f at (t, X)
    Xe = X1;
    he = bracketed_newton(
        [&](double s, double &g, double &dg) {
          rk_step(m_, f, t, X, s, true, K, Xe, stage_);
          guard_rates(Xe, which, g, dg);
        },
        sg * h_hi, 0.0, h_hi, 30, tol());
  }
};

}  // namespace pbc
