// The ILC plant's trial (see plant.hpp).
#include "plant.hpp"

#include <atomic>
#include <cmath>
#include <complex>
#include <thread>

#include <Eigen/Eigenvalues>

#include "impact.hpp"
#include "spread.hpp"

namespace pbc {

namespace {

// A wait between two looks at another thread's progress: the CPU's spin-wait hint, which leaves a
// core's shared resources to the thread being waited for (a yield is a system call each time).
inline void pause() {
#if defined(__x86_64__) || defined(__i386__)
  for (int i = 0; i < 32; ++i) __builtin_ia32_pause();
#else
  std::this_thread::yield();
#endif
}

// tb: (N+1) x nq rows of the feed-forward torques at the samples; X: (N+1) x 2nq out.
// `single`: the one-trial blow-up test (x.x >= 1e12), else the batch's (max |x| >= 1e6).
// `rows` (if given): the count of X's rows written, published as they are (pd_check follows it).
void pd_rollout(const pinocchio::Model &model, pinocchio::Data &data, const VectorXd &x0, const MatrixXd &tb, const MatrixXd &K,
                double t1, int sub, bool single, MatrixXd &X, int how, std::atomic<int> *rows = nullptr) {
  const int N = static_cast<int>(tb.rows()) - 1, n = model.nq;
  const double h = t1 / (N * sub), h2 = 0.5 * h, h6 = h / 6.0;
  X.resize(N + 1, 2 * n);  // sized already by plant_trials: no reallocation under a follower
  X.row(0) = x0.transpose();
  if (rows) rows->store(1, std::memory_order_release);
  VectorXd x = x0, xs(2 * n), tau(n), T0(n), T1(n), TM(n), slope(n);
  VectorXd k1(2 * n), k2(2 * n), k3(2 * n), k4(2 * n);
  auto f = [&](const VectorXd &xx, const VectorXd &T, VectorXd &k) {
    tau = T;
    tau.noalias() -= K * xx;
    k.head(n) = xx.tail(n);
    forward_dynamics(model, data, xx.head(n), xx.tail(n), tau, k.tail(n), how);
  };
  auto fine = [&](int i, VectorXd &out) {  // np.interp of the samples on the fine grid
    if (sub == 1) {
      out = tb.row(i).transpose();
      return;
    }
    const double s = static_cast<double>(i) / sub;
    const int j = std::min(static_cast<int>(std::floor(s)), N);
    if (j >= N) {
      out = tb.row(N).transpose();
      return;
    }
    slope = (tb.row(j + 1) - tb.row(j)).transpose();  // / (xp[j+1] - xp[j]) = 1
    out = slope * (s - j) + tb.row(j).transpose();
  };
  for (int i = 0; i < N * sub; ++i) {
    fine(i, T0);
    fine(i + 1, T1);
    TM = 0.5 * (T0 + T1);
    f(x, T0, k1);
    xs = x + h2 * k1;
    f(xs, TM, k2);
    xs = x + h2 * k2;
    f(xs, TM, k3);
    xs = x + h * k3;
    f(xs, T1, k4);
    x = x + h6 * (k1 + 2.0 * (k2 + k3) + k4);
    if ((i + 1) % sub == 0) {
      const int k = (i + 1) / sub;
      const bool ok = single ? x.dot(x) < 1e12 : x.cwiseAbs().maxCoeff() < 1e6;
      if (!ok) {
        X.bottomRows(N + 1 - k).setConstant(NAN);
        if (rows) rows->store(N + 1, std::memory_order_release);
        return;
      }
      X.row(k) = x.transpose();
      if (rows) rows->store(k + 1, std::memory_order_release);
    }
  }
}

// The mode check's samples claimed so far and whether one failed, shared by the threads checking.
struct ModeCheck {
  std::atomic<int> next{0};
  std::atomic<bool> failed{false};
};

// Whether RK4 with step h damps every fast mode of the PD loop along the trial X ((N+1) x 2n):
// the eigenvalues lambda of [[0, I], [-M^-1 Kq, -M^-1 Kv]] with M frozen at every `stride`-th
// sample, each z = h lambda with |z| >= 1 amplified by |R(z)| <= decay (PDPlant._modes, _rk4_damps).
// Samples are claimed from `mc` until none is left or one fails (mc.failed), so that threads share
// the check; `rows` (if given): X is being written by pd_rollout on another thread, and each sample
// is taken once it is there. A non-finite sample fails (as the caller's test of the rates does).
void pd_check(const pinocchio::Model &model, pinocchio::Data &data, const MatrixXd &X, const MatrixXd &K, int stride, double h,
              double decay, ModeCheck &mc, const std::atomic<int> *rows = nullptr) {
  const int n = model.nq;
  MatrixXd A = MatrixXd::Zero(2 * n, 2 * n);
  A.topRightCorner(n, n).setIdentity();
  Eigen::EigenSolver<MatrixXd> es;
  for (Eigen::Index k = static_cast<Eigen::Index>(mc.next++) * stride; k < X.rows() && !mc.failed; k = static_cast<Eigen::Index>(mc.next++) * stride) {
    if (rows)
      while (rows->load(std::memory_order_acquire) <= k) pause();
    if (!X.row(k).allFinite()) {
      mc.failed = true;
      return;
    }
    const VectorXd q = X.row(k).head(n).transpose();
    pinocchio::crba(model, data, CRef(q), pinocchio::Convention::LOCAL);
    MatrixXd M = data.M;
    M.triangularView<Eigen::StrictlyLower>() = M.transpose().triangularView<Eigen::StrictlyLower>();
    const MatrixXd Mi = M.inverse();
    A.bottomLeftCorner(n, n).noalias() = -Mi * K.leftCols(n);
    A.bottomRightCorner(n, n).noalias() = -Mi * K.rightCols(n);
    es.compute(A, false);
    for (Eigen::Index i = 0; i < es.eigenvalues().size(); ++i) {
      const std::complex<double> z = h * es.eigenvalues()[i];
      const std::complex<double> R = 1.0 + z * (1.0 + z * (0.5 + z * (1.0 / 6.0 + z / 24.0)));
      if (std::abs(z) >= 1.0 && !(std::abs(R) <= decay)) {
        mc.failed = true;
        return;
      }
    }
  }
}

void record_trial(const Robot &r, Work &w, int c, int other, Trial &t) {
  const int n = r.nq;
  const Contact &cm = r.contacts[c];
  const Eigen::Index k = cm.view_P.rows();
  t.Y.resize(t.X.rows(), 2 * k);
  t.Y.leftCols(k).noalias() = t.X.leftCols(n) * cm.view_P.transpose();
  t.Y.leftCols(k).rowwise() += cm.view_c.transpose();
  t.Y.rightCols(k).noalias() = t.X.rightCols(n) * cm.view_P.transpose();
  t.finite = t.X.allFinite();
  if (!t.finite) return;
  const Points &p = r.contacts[c].points;
  MatrixXd psi = p.P * t.X.leftCols(n).transpose();
  psi.colwise() += p.c;
  const MatrixXd cs = psi.array().cos().matrix(), sn = psi.array().sin().matrix();
  t.Z.noalias() = p.B * cs;
  t.Z.noalias() -= p.A * sn;
  const Eigen::Index N = t.X.rows() - 1;
  const VectorXd q = t.X.row(N).head(n).transpose(), v = t.X.row(N).tail(n).transpose();
  const ImpactOut imp = impact(r, w, c, other, q, v);
  t.x_post = r.to_view(other, imp.q_post, imp.v_post);
  t.step_x = imp.step_x, t.step_z = imp.step_z, t.liftoff = imp.liftoff, t.valid = imp.valid;
}

}  // namespace

int plant_trials(const Robot &r, int contact, int other, const MatrixXd &x0, const std::vector<MatrixXd> &tb, const MatrixXd &K, double t1,
                 int sub, int max_sub, bool single, double decay, int stride, int threads, std::vector<Trial> &out) {
  const int B = static_cast<int>(x0.cols()), n = r.nq, N = static_cast<int>(tb[0].rows()) - 1, how = r.contacts[contact].dynamics;
  const pinocchio::Model &model = r.contacts[contact].model;
  out.assign(B, Trial());
  for (Trial &t : out) t.X.resize(N + 1, 2 * n);
  while (true) {
    const double h = t1 / (N * sub);
    const MatrixXd &X = out[0].X;
    ModeCheck mc;
    if (sub < max_sub && B < threads) {
      // a core would idle: it checks the first trial's modes as the trial runs, and the trial's
      // thread takes what is left when it ends (the helper may have been kept from running)
      std::atomic<int> rows{0};
      spread(r, B + 1, threads, [&](int b, Work &w) {
        if (b == B) {
          pd_check(model, w.data[contact], X, K, stride, h, decay, mc, &rows);
          return;
        }
        pd_rollout(model, w.data[contact], x0.col(b), tb[b], K, t1, sub, single, out[b].X, how, b == 0 ? &rows : nullptr);
        if (b == 0) pd_check(model, w.data[contact], X, K, stride, h, decay, mc);
      });
    } else {
      spread(r, B, threads, [&](int b, Work &w) { pd_rollout(model, w.data[contact], x0.col(b), tb[b], K, t1, sub, single, out[b].X, how); });
      if (sub >= max_sub) break;
      if (X.rightCols(n).allFinite()) {
        std::unique_ptr<Work> w = r.take();
        pd_check(model, w->data[contact], X, K, stride, h, decay, mc);
        r.give(std::move(w));
      }
    }
    if (sub >= max_sub || (X.rightCols(n).allFinite() && !mc.failed)) break;
    sub = std::min(2 * sub, max_sub);
  }
  spread(r, B, threads, [&](int b, Work &w) { record_trial(r, w, contact, other, out[b]); });
  return sub;
}

}  // namespace pbc
