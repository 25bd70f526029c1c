// pinbiped._core: the compiled hybrid core, bound with boost.python + eigenpy so that the
// pinocchio.Model objects pinbiped builds in Python pass straight in (import pinocchio first:
// its converters are registered there). Python (pinbiped/core.py) packs a Biped into a Robot once,
// walks batches of robots here (threads across robots, the GIL released) and builds the records.
#include <boost/python.hpp>
#include <eigenpy/eigenpy.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <memory>

#include <pinocchio/algorithm/aba.hpp>

#include "controllers.hpp"
#include "dgf.hpp"
#include "dop853.hpp"
#include "engine.hpp"
#include "plant.hpp"
#include "robot.hpp"
#include "spread.hpp"

namespace bp = boost::python;
using namespace pbc;

namespace {

std::vector<int> ints(const bp::object &seq) {
  std::vector<int> out;
  for (bp::ssize_t i = 0; i < bp::len(seq); ++i) out.push_back(bp::extract<int>(seq[i]));
  return out;
}

void add_contact(Robot &r, const pinocchio::Model &model, const pinocchio::Model &ext, const MatrixXd &P, const VectorXd &c,
                 const MatrixXd &A, const MatrixXd &B, const MatrixXd &link_P, const VectorXd &link_c, const MatrixXd &joint_D,
                 const MatrixXd &view_P, const VectorXd &view_c, const VectorXd &actuated, const bp::object &others,
                 const bp::object &ext_frame) {
  Contact k;
  k.model = model;
  k.ext = ext;
  k.points = Points{P, A, B, c};
  k.link_P = link_P;
  k.link_c = link_c;
  k.joint_D = joint_D;
  k.view_P = view_P;
  k.view_c = view_c;
  k.actuated = actuated;
  k.all_actuated = (actuated.array() != 0.0).all();
  k.others = ints(others);
  k.ext_frame = ints(ext_frame);
  r.nq = model.nq;
  r.contacts.push_back(std::move(k));
  r.forget_works();
}

// how every contact's flow evaluates its dynamics (a Dynamics, chosen by pinbiped.core)
void set_dynamics(Robot &r, int how) {
  for (Contact &c : r.contacts) c.dynamics = how;
}

void set_guard(Robot &r, double min_step_length, double min_step_time, double max_step_time, double fall_height, bool behind_fall,
               bool has_fall) {
  r.guard = Guard{min_step_length, min_step_time, max_step_time, fall_height, behind_fall, has_fall};
}

std::shared_ptr<Tableau> rk4_tableau(const MatrixXd &A, const VectorXd &b, const VectorXd &c) {
  auto m = std::make_shared<Tableau>();
  m->A = A, m->b = b, m->c = c, m->order = 4, m->adaptive = false;
  return m;
}

std::shared_ptr<Tableau> dop853_tableau(const MatrixXd &A, const VectorXd &b, const VectorXd &c, const VectorXd &e5, const VectorXd &e3,
                                        const MatrixXd &A_extra, const VectorXd &c_extra, const MatrixXd &D) {
  auto m = std::make_shared<Tableau>();
  m->A = A, m->b = b, m->c = c, m->e5 = e5, m->e3 = e3, m->A_extra = A_extra, m->c_extra = c_extra, m->D = D;
  m->order = 8, m->adaptive = true;
  return m;
}

// Walk robots from pinned states X0 (columns) on stance contacts `contacts`, `threads` at a time.
// The batch's records in four pieces, so that Python converts four objects, not three per robot:
// the samples of every robot side by side (columns: t, q, v, tau, contact, step, stance_x), the
// events likewise (see Walker::reset), per robot a row (status, why, its three values, dynamics
// evaluations, samples, events), and the law's reasons [(robot, text)] where there is one.
bp::tuple walk(const Robot &r, const Tableau &m, bp::object law_obj, const MatrixXd &X0, const bp::object &contacts, bool record,
               double dt, double rtol, double atol, double max_step, double t_max, int steps, int threads) {
  const Law *law = nullptr;
  if (!law_obj.is_none()) law = bp::extract<const Law *>(law_obj);
  Options o;
  o.adaptive = m.adaptive, o.record = record, o.dt = dt, o.rtol = rtol, o.atol = atol, o.max_step = max_step, o.t_max = t_max;
  o.steps = steps;
  const std::vector<int> con = ints(contacts);
  const int B = static_cast<int>(X0.cols());
  std::vector<Result> res(B);
  {
    PyThreadState *save = PyEval_SaveThread();  // the walk touches no Python object
    spread(r, B, threads, [&](int b, Work &w) { res[b] = Walker(r, w, m, law, o, X0.col(b), con[b], b).run(); });
    PyEval_RestoreThread(save);
  }
  const int n = r.nq, width_s = 3 * n + 4, width_e = 4 + 8 * n + 6;
  Eigen::Index ns = 0, ne = 0;
  for (const Result &x : res) ns += x.n_samples, ne += x.n_events;
  MatrixXd S(width_s, ns), E(width_e, ne), info(B, 8);
  Eigen::Index is = 0, ie = 0;
  bp::list whys;
  for (int b = 0; b < B; ++b) {
    const Result &x = res[b];
    S.middleCols(is, x.n_samples) = Eigen::Map<const MatrixXd>(x.samples.data(), width_s, x.n_samples);
    E.middleCols(ie, x.n_events) = Eigen::Map<const MatrixXd>(x.events.data(), width_e, x.n_events);
    is += x.n_samples, ie += x.n_events;
    info.row(b) << x.status, x.why, x.val[0], x.val[1], x.val[2], static_cast<double>(x.evals), x.n_samples, x.n_events;
    if (!x.law_why.empty()) whys.append(bp::make_tuple(b, x.law_why));
  }
  return bp::make_tuple(S, E, info, whys);
}

std::shared_ptr<VPDWLaw> vpdw_law(const MatrixXd &params, const bp::list &B, const bp::list &cH, const bp::list &cH0, double Mg) {
  auto law = std::make_shared<VPDWLaw>();
  for (Eigen::Index i = 0; i < params.rows(); ++i) {
    const auto p = params.row(i);
    law->params.push_back(VPDWParams{p[0], p[1], p[2], p[3], p[4], p[5], p[6], p[7], p[8] != 0.0, {p[9], p[10], p[11], p[12]}});
  }
  for (bp::ssize_t c = 0; c < bp::len(B); ++c) {
    law->B.push_back(bp::extract<MatrixXd>(B[c]));
    law->cH.push_back(bp::extract<VectorXd>(cH[c]));
    law->cH0.push_back(bp::extract<double>(cH0[c]));
  }
  law->Mg = Mg;
  return law;
}

std::shared_ptr<DGFTable> dgf_table(const VectorXd &flat, int intervals, int n, double h) {
  auto t = std::make_shared<DGFTable>();
  t->c = flat, t->intervals = intervals, t->n = n, t->h = h;
  return t;
}

// The DGF tracker: steps as columns (T, x0, xf, landing direction, lands), gains per input.
std::shared_ptr<DGFLaw> dgf_law(const std::shared_ptr<DGFTable> &table, const MatrixXd &RinvBt_T, const VectorXd &T, const MatrixXd &X0,
                                const MatrixXd &XF, const MatrixXd &D, const VectorXd &lands, const VectorXd &kp, const VectorXd &kd,
                                const VectorXd &u_eq, const bp::list &S, double landing_accel, bool replan, const VectorXd &windows) {
  auto law = std::make_shared<DGFLaw>();
  law->table = table;
  law->RinvBt_T = RinvBt_T;
  for (Eigen::Index k = 0; k < T.size(); ++k) law->steps.push_back(DGFStep{T[k], X0.col(k), XF.col(k), D.col(k), lands[k] != 0.0});
  law->kp = kp, law->kd = kd, law->u_eq = u_eq;
  for (bp::ssize_t c = 0; c < bp::len(S); ++c) law->S.push_back(bp::extract<MatrixXd>(S[c]));
  law->landing_accel = landing_accel;
  law->replan = replan;
  law->windows.assign(windows.data(), windows.data() + windows.size());
  return law;
}

// The ILC plant's trials (PDPlant._trials, see plant.hpp; the other contact touches down) from view
// states X0 (2n x B) with inputs
// ubars ((N+1) x n each): pinned by q = Pinv theta + d, v = Pinv theta_dot, feed-forward tables
// (ubar - kp_c) P. (sub, [(y, dy, toe, fall, y_post, dy_post, step, liftoff, valid, finite)]):
// fall None without a fall frame.
bp::tuple plant_trials_py(const Robot &r, int contact, const MatrixXd &X0, const bp::list &ubars, const MatrixXd &Pinv,
                          const VectorXd &d, const VectorXd &kp_c, const MatrixXd &K, double t1, int sub, int max_sub, bool single, double decay,
                          int stride, int threads) {
  const Contact &cm = r.contacts[contact];
  const int other = cm.others.at(0);  // a biped: the one other contact touches down
  const Eigen::Index n = cm.view_P.rows(), B = X0.cols();
  MatrixXd x0(2 * r.nq, B);
  x0.topRows(r.nq).noalias() = Pinv * X0.topRows(n);
  x0.topRows(r.nq).colwise() += d;
  x0.bottomRows(r.nq).noalias() = Pinv * X0.bottomRows(n);
  std::vector<MatrixXd> tb(B);
  for (Eigen::Index b = 0; b < B; ++b) {
    const MatrixXd u = bp::extract<MatrixXd>(ubars[b]);
    tb[b].noalias() = (u.rowwise() - kp_c.transpose()) * cm.view_P;
  }
  std::vector<Trial> out;
  {
    PyThreadState *save = PyEval_SaveThread();  // the trials touch no Python object
    sub = plant_trials(r, contact, other, x0, tb, K, t1, sub, max_sub, single, decay, stride, threads, out);
    PyEval_RestoreThread(save);
  }
  bp::list rows;
  for (const Trial &t : out) {
    const MatrixXd y = t.Y.leftCols(n), dy = t.Y.rightCols(n);
    if (!t.finite) {
      rows.append(bp::make_tuple(y, dy, bp::object(), bp::object(), bp::object(), bp::object(), bp::object(), NAN, false, false));
      continue;
    }
    const VectorXd toe = t.Z.row(0).transpose(), y_post = t.x_post.head(n), dy_post = t.x_post.tail(n);
    const VectorXd step = (VectorXd(2) << t.step_x, t.step_z).finished();
    const bp::object fall = r.guard.has_fall ? bp::object(VectorXd(t.Z.row(t.Z.rows() - 1).transpose())) : bp::object();
    rows.append(bp::make_tuple(y, dy, toe, fall, y_post, dy_post, step, t.liftoff, t.valid, true));
  }
  return bp::make_tuple(sub, rows);
}

// Seconds per forward-dynamics evaluation of `model` in a C++ loop of `calls`, by `how` (a Dynamics),
// at the states (columns of Q, V) in turn and torque tau: the benchmarks' floor, at the states a walk
// visits.
double dynamics_seconds(const pinocchio::Model &model, const MatrixXd &Q, const MatrixXd &V, const VectorXd &tau, int calls, int how) {
  pinocchio::Data data(model);
  VectorXd a(model.nv);
  const int K = static_cast<int>(Q.cols());
  double sink = 0;
  PyThreadState *save = PyEval_SaveThread();
  const auto t0 = std::chrono::steady_clock::now();
  for (int i = 0; i < calls; ++i) {
    forward_dynamics(model, data, Q.col(i % K), V.col(i % K), tau, a, how);
    sink += a[0];
  }
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  PyEval_RestoreThread(save);
  return std::isfinite(sink) ? s / std::max(1, calls) : NAN;
}

}  // namespace

BOOST_PYTHON_MODULE(_core) {
  eigenpy::enableEigenPy();
  bp::import("pinocchio");
  bp::scope().attr("pinocchio_version") = PINBIPED_PIN_VERSION;
  bp::class_<Robot, boost::noncopyable>("Robot", "A Biped packed for the compiled core (built by pinbiped.core).", bp::init<>())
      .def("add_contact", &add_contact)
      .def("set_guard", &set_guard)
      .def("set_dynamics", &set_dynamics)
      .def_readonly("nq", &Robot::nq);
  bp::class_<Tableau, std::shared_ptr<Tableau>, boost::noncopyable>("Tableau", bp::no_init);
  bp::def("rk4_tableau", &rk4_tableau);
  bp::def("dop853_tableau", &dop853_tableau);
  bp::class_<Law, std::shared_ptr<Law>, boost::noncopyable>("Law", bp::no_init);
  bp::class_<VPDWLaw, bp::bases<Law>, std::shared_ptr<VPDWLaw>, boost::noncopyable>("VPDWLaw", bp::no_init);
  bp::def("vpdw_law", &vpdw_law);
  bp::class_<DGFTable, std::shared_ptr<DGFTable>, boost::noncopyable>("DGFTable", bp::no_init);
  bp::class_<DGFLaw, bp::bases<Law>, std::shared_ptr<DGFLaw>, boost::noncopyable>("DGFLaw", bp::no_init);
  bp::def("dgf_table", &dgf_table);
  bp::def("dgf_law", &dgf_law);
  bp::scope().attr("dgf_max_state") = DGF_NMAX;
  bp::def("walk", &walk);
  bp::def("plant_trials", &plant_trials_py);
  bp::def("dynamics_seconds", &dynamics_seconds);
}
