// The ILC plant's trial (controllers/ilc_plant.py, PDPlant): the closed loop, fixed-step RK4 with
// `sub` steps per sample on the pinned model, torque tau = T(t) - K [q; v] with T linear between
// the samples of a tabulated feed-forward (the states at the samples, NaN after a blow-up); the
// check that RK4 damps the loop's fast modes along it; and what the trial records: the other
// contact's and the fall frame's heights at the samples and the touchdown at its end. Compiled in
// its own translation unit (plant.cpp: Eigen's eigenvalue solver stays out of bindings.cpp).
#pragma once

#include <vector>

#include "robot.hpp"

namespace pbc {

// What a trial records beside its states X: Y, X in the view; Z, the heights of the other contacts (then the fall
// frame) at the samples (rows); the touchdown at t1 (impact of contact `other`), its post-impact
// state in the new stance's view, the step (x, z) and the old stance point's lift-off rate.
struct Trial {
  MatrixXd X, Y, Z;  // X pinned; Y the same in the view (angles, rates) of contact c
  VectorXd x_post;
  double step_x = NAN, step_z = NAN, liftoff = NAN;
  bool finite = false, valid = false;
};

// The trials from pinned states x0 (columns) with feed-forward tables tb ((N+1) x nq each): `sub` RK4
// steps per sample, doubled (up to max_sub) until RK4 damps the first trial's fast modes (|R(h
// lambda)| <= decay, M frozen every `stride`-th sample; ilc_plant.PDPlant._substeps), then each
// trial's records, on `threads` threads (one the batch leaves idle checks the first trial's modes
// as it runs); `single`: the one-trial blow-up test. Returns the sub used.
int plant_trials(const Robot &r, int contact, int other, const MatrixXd &x0, const std::vector<MatrixXd> &tb, const MatrixXd &K, double t1,
                 int sub, int max_sub, bool single, double decay, int stride, int threads, std::vector<Trial> &out);

}  // namespace pbc
