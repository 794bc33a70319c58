// coopid.simulator.closed_loop with its projection (project) and recording (_record): the loop
// of one run, on the plant's Dynamics, with the controller computed on its own model's.
#include <Eigen/Dense>

#include <algorithm>
#include <cmath>
#include <atomic>
#include <cstring>
#include <exception>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "engine.hpp"

namespace coopid {

namespace {

void copy_error(char* err, int errlen, const char* what) {
  if (err == nullptr || errlen <= 0) return;
  std::strncpy(err, what, static_cast<size_t>(errlen - 1));
  err[errlen - 1] = 0;
}

class Loop {
 public:
  // `run`: the settings the runs share (record, station keeping)
  Loop(const CoopidEngineSystem& plant, const CoopidEngineSystem* model, const CoopidEngineRun& run)
      : plant_(plant, run.record || run.station_keeping || (model == nullptr && plant.flying)),
        // the controller's model; with measurement noise and no model of its own, the plant's twin
        // (its terms at the measured state, the plant's Pinocchio data left at the true state)
        model_(model ? std::make_unique<Dynamics>(*model, model->flying)
                     : run.noise ? std::make_unique<Dynamics>(plant, run.record || run.station_keeping || plant.flying)
                                 : nullptr),
        ctrl_(model ? *model : plant),
        nv_(plant.nv), nu_(plant.nu), nc_(plant.d * plant.ng), d_(plant.d) {}

  void run(const CoopidEngineRun& run, CoopidEngineOut& o) {
    r_ = &run;
    failed_ = false;
    line_.clear();
    written_ = 0;
    ctrl_.reset(run);
    loop(o);
  }

 private:
  // The controller at sample `idx` and state (q, v), whose plant terms `t` are factored
  bool control(int idx, const VectorXd& q, const VectorXd& v, Terms& t, VectorXd& u_cmd, VectorXd& u,
               VectorXd* err) {
    if (!model_) {
      if (r_->control) return call_back(idx, q, v, t, plant_, u_cmd, u);
      ctrl_.command(idx, q, v, t, plant_, u_cmd, u, err);
      return true;
    }
    model_->full_terms(q, v, tm_);
    if (r_->control) return call_back(idx, q, v, tm_, *model_, u_cmd, u);
    if (!model_->factor(tm_)) return false;
    ctrl_.command(idx, q, v, tm_, *model_, u_cmd, u, err);
    return true;
  }
  // A controller in Python (CoopidEngineRun::control) at sample `idx`; false when it raised
  bool call_back(int idx, const VectorXd& q, const VectorXd& v, Terms& t, Dynamics& dyn, VectorXd& u_cmd,
                 VectorXd& u) {
    const int stride = r_->traj_stride;
    const double time = (idx / stride + 0.5 * (idx % stride)) * r_->dt;  // t_k, t_k + dt/2, t_k + dt
    const CoopidControlBuffers& b = *r_->control_buffers;
    const auto put = [](double* dst, const auto& src) {
      Eigen::Map<RowMatrixXd>(dst, src.rows(), src.cols()) = src;
    };
    dyn.fill_mass(t);  // M (in Pinocchio's data since crba) is the controller's to read
    put(b.q, q);
    put(b.v, v);
    put(b.M, t.M);
    put(b.h, t.h);
    put(b.Jc, t.Jc);
    put(b.drift, t.drift);
    put(b.vrel, t.vrel);
    put(b.perr, t.perr);
    put(b.G, t.G);
    put(b.J_object, t.Jo);
    put(b.drift_object, t.oacc);
    put(b.object_pose, t.opose);
    put(b.object_velocity, t.ovel);
    if (t.Jb.size() > 0) {  // the base's task frame (computed whenever a run records)
      put(b.J_base, t.Jb);
      put(b.drift_base, t.bacc);
      put(b.base_pose, t.bpose);
      put(b.base_velocity, t.bvel);
    }
    for (size_t i = 0; i < t.rot.size(); ++i) {
      put(b.rot + 9 * i, t.rot[i]);
      put(b.grasp_points + 3 * i, t.gpt[i]);
    }
    failed_ = r_->control(r_->control_ctx, time) != 0;
    if (failed_) return false;
    u_cmd = Eigen::Map<const VectorXd>(b.u_cmd, nu_);
    u = Eigen::Map<const VectorXd>(b.u, nu_);
    return true;
  }
  // The plant's generalised forces beyond S^T u at velocity v (and the q of the last terms): its
  // passive joint torques -damping v - friction tanh(v / eps), and the pushes that act over the
  // step (coopid.dynamics.forward_dynamics); null when there are none
  const VectorXd* passive_torque(const VectorXd& v) {
    if (r_->damping == nullptr && pushing_.empty()) return nullptr;
    if (r_->damping != nullptr) {
      for (int i = 0; i < nv_; ++i)
        passive_[i] = -r_->damping[i] * v[i] - r_->friction[i] * std::tanh(v[i] / r_->friction_eps);
    } else {
      passive_.setZero();
    }
    for (const int i : pushing_) plant_.add_frame_wrench(r_->push_frame[i], r_->push_wrench + i * d_, passive_);
    return &passive_;
  }
  // coopid.disturbances.active_pushes: the pushes acting over the step that starts at tk
  void find_pushes(double tk) {
    pushing_.clear();
    for (int i = 0; i < r_->n_push; ++i)
      if (r_->push_start[i] - 1e-9 <= tk && tk < r_->push_end[i] - 1e-9) pushing_.push_back(i);
  }
  // coopid.disturbances.measured: the state the controller reads at control sample j
  void measure(int j, const VectorXd& q, const VectorXd& v) {
    const Eigen::Map<const VectorXd> row(r_->noise + static_cast<long>(j) * 2 * nv_, 2 * nv_);
    dqm_ = row.head(nv_);
    plant_.integrate(q, dqm_, qm_);
    vm_ = v + row.tail(nv_);
  }
  // coopid.disturbances.quantised
  void quantise(VectorXd& u) const {
    for (int i = 0; i < nu_; ++i)
      if (r_->quantum[i] > 0) u[i] = r_->quantum[i] * std::nearbyint(u[i] / r_->quantum[i]);
  }
  // coopid.simulator's delay line: the input computed now enters, the one computed `delay` samples
  // ago (zero before the first) comes out into u
  void delay_input(VectorXd& u) {
    const int n = r_->delay + 1;
    if (static_cast<int>(line_.size()) != n) line_.assign(static_cast<size_t>(n), VectorXd::Zero(nu_));
    line_[static_cast<size_t>(written_ % n)] = u;
    ++written_;
    u = line_[static_cast<size_t>(written_ % n)];
  }
  void loop(CoopidEngineOut& o);
  bool project(VectorXd& q, VectorXd& v, Terms& t);
  void record(int k, const VectorXd& q, const VectorXd& v, const Terms& t, const VectorXd& u, const VectorXd& u_cmd,
              const VectorXd& vdot, const VectorXd& lam, CoopidEngineOut& o);

  const CoopidEngineRun* r_ = nullptr;
  Dynamics plant_;
  std::unique_ptr<Dynamics> model_;  // the controller's model when it is not the plant
  Controller ctrl_;
  const int nv_, nu_, nc_, d_;
  bool failed_ = false;  // the Python controller raised
  std::vector<int> pushing_;  // the plant's pushes acting over this step
  VectorXd dqm_, qm_, vm_;    // the measured state (measurement noise)
  VectorXd passive_ = VectorXd::Zero(nv_);  // the plant's passive joint torques
  std::vector<VectorXd> line_;  // the actuation delay line (delay + 1 inputs)
  long written_ = 0;            // inputs written into it in this run
  Terms tm_;  // the controller model's terms
  VectorXd q0_, v0_, kth_[4], kv_[4], theta_, qi_, vi_, ui_, uc_, lami_;  // the RKMK4 stages
  VectorXd dq_, q_old_;  // the projection's steps
};

// coopid.simulator.project; false when M or the constraint's metric is singular. The Gauss-Newton
// steps read only Jc and perr (Dynamics::grasp_errors); the velocity projection M at the final q,
// through the KKT factorisation (M^-1 = U^-T D^-1 U^-1). The grasp errors come from crba, which
// leaves M beside them: one step almost always reaches the tolerance, so the errors at the new q
// are the last ones and their M the one the velocity projection needs.
bool Loop::project(VectorXd& q, VectorXd& v, Terms& t) {
  const double tol = r_->projection_tolerance;
  // t's q terms (M, Jc, perr) are at q: grasp_errors(q, t) on entry, and after every step
  for (int it = 0; it < 20; ++it) {
    if (it > 0) plant_.grasp_errors(q, t);
    if (max_abs(t.perr) <= 0.01 * tol) break;
    dq_ = -min_norm_full_rank(t.Jc, t.perr);
    q_old_ = q;
    plant_.integrate(q_old_, dq_, q);
    if (it == 19) plant_.grasp_errors(q, t);
  }
  plant_.fill_mass(t);
  if (!plant_.factor(t)) return false;
  plant_.project_velocity(t, v);
  return true;
}

void Loop::record(int k, const VectorXd& q, const VectorXd& v, const Terms& t, const VectorXd& u,
                  const VectorXd& u_cmd, const VectorXd& vdot, const VectorXd& lam, CoopidEngineOut& o) {
  const auto& s = plant_.s;
  const int ps = plant_.ps, nc = nc_, nv = nv_, nu = nu_, d = d_;
  Eigen::Map<VectorXd>(o.q + static_cast<long>(k) * s.nq, s.nq) = q;
  Eigen::Map<VectorXd>(o.v + static_cast<long>(k) * nv, nv) = v;
  Eigen::Map<VectorXd>(o.object_pose + static_cast<long>(k) * ps, ps) = t.opose;
  Eigen::Map<VectorXd>(o.object_velocity + static_cast<long>(k) * d, d) = t.ovel;
  Eigen::Map<VectorXd>(o.base_pose + static_cast<long>(k) * ps, ps) = t.bpose;
  Eigen::Map<VectorXd>(o.base_velocity + static_cast<long>(k) * d, d) = t.bvel;
  Eigen::Map<VectorXd>(o.joint_torque + static_cast<long>(k) * nu, nu) = u;
  Eigen::Map<VectorXd>(o.commanded_torque + static_cast<long>(k) * nu, nu) = u_cmd;
  const VectorXd f = ctrl_.wrench_map(t) * lam;  // Terms.wrench_on_object
  const MatrixXd GGt = t.G * t.G.transpose();  // split_wrench, minimum norm: G^+ G f
  const VectorXd fm = t.G.transpose() * GGt.ldlt().solve(t.G * f);
  Eigen::Map<VectorXd>(o.grasp_wrench + static_cast<long>(k) * nc, nc) = f;
  Eigen::Map<VectorXd>(o.motion_wrench + static_cast<long>(k) * nc, nc) = fm;
  Eigen::Map<VectorXd>(o.internal_wrench + static_cast<long>(k) * nc, nc) = f - fm;
  plant_.base_wrenches(q, v, vdot, lam, o.base_wrench + static_cast<long>(k) * s.na * d);
  o.constraint_residual[k] = max_abs(t.perr);
  o.velocity_residual[k] = max_abs(t.vrel);
  plant_.momentum(o.momentum + static_cast<long>(k) * d);
  o.kinetic_energy[k] = plant_.kinetic_energy();
}

void Loop::loop(CoopidEngineOut& o) {
  const auto& s = plant_.s;
  const auto& r = *r_;
  const int n = r.n_steps + 1, stride = r.traj_stride, ps = plant_.ps, d = d_;
  const double dt = r.dt, tol = r.projection_tolerance;
  const bool bg = r.bg_kp != 0.0 || r.bg_kd != 0.0;
  VectorXd q = Eigen::Map<const VectorXd>(r.q0, s.nq);
  VectorXd v = Eigen::Map<const VectorXd>(r.v0, nv_);
  VectorXd u = VectorXd::Zero(nu_), u_cmd = VectorXd::Zero(nu_), vdot, lam, e;
  Terms t, ti;
  const int n_vars = r.station_keeping ? 2 * d : d;
  o.status = COOPID_OK;
  o.fail_step = -1;
  o.residual = 0.0;
  o.projections = 0;
  o.rows = n;
  int k = 0;
  for (k = 0; k < n; ++k) {
    // the test for a projection reads only the grasp errors and Jc v, so the velocity terms and
    // the task frames wait for the q and v the step keeps (coopid.simulator computes them twice
    // when it projects); Jc v is the constraint velocity full_terms computes again from the frames'
    plant_.grasp_errors(q, t);
    t.vrel.noalias() = t.Jc * v;
    bool factored = false;  // the KKT factorisation at this q, which the projection leaves
    const bool projecting = std::max(max_abs(t.perr), max_abs(t.vrel)) > tol;
    if (projecting && !project(q, v, t)) {
      o.status = COOPID_SINGULAR;
      break;
    }
    plant_.full_terms(q, v, t, true);  // M, the placements, J, Jc and perr are at q
    if (projecting) {
      factored = true;
      ++o.projections;
      const double residual = max_abs(t.perr);
      if (!(residual <= r.divergence_residual)) {
        o.status = COOPID_GRASP_RESIDUAL;
        o.residual = residual;
        break;
      }
    }
    if (!factored && !plant_.factor(t)) {
      o.status = COOPID_SINGULAR;
      break;
    }
    const bool sample = r.hold == 0 || k % r.hold == 0;
    if (sample) {
      const bool noisy = r.noise != nullptr;
      if (noisy) measure(k / r.hold, q, v);
      if (!control(k * stride, noisy ? qm_ : q, noisy ? vm_ : v, t, u_cmd, u, r.record ? nullptr : &e)) {
        o.status = failed_ ? COOPID_CONTROLLER_ERROR : COOPID_SINGULAR;
        break;
      }
      if (!u.allFinite()) {
        o.status = COOPID_NONFINITE_INPUT;
        break;
      }
      if (r.delay > 0) delay_input(u);
      if (r.quantum != nullptr) quantise(u);
    }
    if (!r.record) {  // the fitness errors: the plant's object error at every sample
      if (!sample || model_) e = ctrl_.pose_error(r.traj_pose + static_cast<long>(k) * stride * ps, t.opose);
      double* row = o.errors + static_cast<long>(k) * n_vars;
      for (int i = 0; i < d; ++i) row[i] = std::fabs(e[i]);
      if (r.station_keeping) {
        const VectorXd eb = ctrl_.pose_error(r.base_hold, t.bpose);
        for (int i = 0; i < d; ++i) row[d + i] = std::fabs(eb[i]);
      }
    }
    // the forward dynamics where the controller was just computed on the same terms (its sample, and
    // every Runge-Kutta stage when it runs at each): its affine map [v'; lam] = A u + b holds them
    // (the same KKT solve of the same terms) unless Baumgarte correction, passive torques or pushes
    // change the right-hand side, the controller's model is not the plant or it runs in Python
    const double tk = k * dt;
    find_pushes(tk);
    const bool passive = r.damping != nullptr || !pushing_.empty();
    const bool affine = !model_ && !bg && !r.control && !passive;  // the stages' too (hold 0)
    if (sample && affine) ctrl_.affine(u, vdot, lam);
    else plant_.forward(t, u, r.bg_kp, r.bg_kd, vdot, lam, passive_torque(v));
    if (r.record) record(k, q, v, t, u, u_cmd, vdot, lam, o);
    if (k == n - 1) break;
    // coopid.simulator.rkmk4_step
    q0_ = q;
    v0_ = v;
    kth_[0] = v0_;
    kv_[0] = vdot;
    const double cs[3] = {0.5, 0.5, 1.0};
    bool singular = false;
    for (int st = 0; st < 3 && !singular; ++st) {
      const double c = cs[st];
      theta_ = (c * dt) * kth_[st];
      plant_.integrate(q0_, theta_, qi_);
      vi_ = v0_ + (c * dt) * kv_[st];
      if (r.hold != 0) {  // the held input needs only the dynamics, not the controller's tasks
        plant_.constraint_terms(qi_, vi_, ti, bg);
        singular = !plant_.factor(ti);
        if (!singular) plant_.forward(ti, u, r.bg_kp, r.bg_kd, kv_[st + 1], lami_, passive_torque(vi_));
      } else {
        if (model_) plant_.constraint_terms(qi_, vi_, ti);
        else plant_.full_terms(qi_, vi_, ti);
        singular = !plant_.factor(ti) || !control(k * stride + (st == 2 ? 2 : 1), qi_, vi_, ti, uc_, ui_, nullptr);
        if (!singular && affine) ctrl_.affine(ui_, kv_[st + 1], lami_);
        else if (!singular) plant_.forward(ti, ui_, r.bg_kp, r.bg_kd, kv_[st + 1], lami_, passive_torque(vi_));
      }
      plant_.dexp_inv(q0_, theta_, vi_, kth_[st + 1]);
    }
    if (singular) {  // as numpy's LinAlgError in the step: the sample is not counted
      o.status = failed_ ? COOPID_CONTROLLER_ERROR : COOPID_SINGULAR;
      break;
    }
    const double w[4] = {dt / 6.0, dt / 3.0, dt / 3.0, dt / 6.0};
    theta_ = w[0] * kth_[0];
    vi_ = w[0] * kv_[0];
    for (int i = 1; i < 4; ++i) {
      theta_ += w[i] * kth_[i];
      vi_ += w[i] * kv_[i];
    }
    plant_.integrate(q0_, theta_, q);
    v = v0_ + vi_;
    if (!(q.allFinite() && v.allFinite()) || v.cwiseAbs().maxCoeff() > r.max_state) {
      o.status = COOPID_DIVERGED;
      ++k;
      break;
    }
  }
  if (o.status != COOPID_OK) {
    o.rows = k;
    o.fail_step = o.status == COOPID_DIVERGED ? k - 1 : k;
  }
  o.rank_deficient = ctrl_.rank_deficient;
}

}  // namespace

}  // namespace coopid

extern "C" int coopid_engine_run_gains(const CoopidEngineSystem* plant, const CoopidEngineSystem* model,
                                       const CoopidEngineRun* run, int P, const double* kp, const double* kd,
                                       const double* base_kp, const double* base_kd, double* errors, int n_vars,
                                       int* rows, int* status, int* fail_step, int* projections, int* rank_deficient,
                                       double* residual, int threads, char* err, int errlen) {
  const int d = plant->d;
  const long n = static_cast<long>(run->n_steps) + 1;
  std::vector<CoopidEngineRun> runs(static_cast<size_t>(std::max(P, 0)), *run);
  std::vector<CoopidEngineOut> outs(runs.size(), CoopidEngineOut{});
  for (int i = 0; i < P; ++i) {
    runs[i].kp = kp + static_cast<long>(i) * d;
    runs[i].kd = kd + static_cast<long>(i) * d;
    runs[i].base_kp = base_kp + static_cast<long>(i) * d;
    runs[i].base_kd = base_kd + static_cast<long>(i) * d;
    outs[i].errors = errors + i * n * n_vars;
  }
  const int code = coopid_engine_run(plant, model, runs.data(), outs.data(), P, threads, err, errlen);
  for (int i = 0; i < P && code == 0; ++i) {
    rows[i] = outs[i].rows;
    status[i] = outs[i].status;
    fail_step[i] = outs[i].fail_step;
    projections[i] = outs[i].projections;
    rank_deficient[i] = outs[i].rank_deficient;
    residual[i] = outs[i].residual;
  }
  return code;
}

extern "C" int coopid_engine_run(const CoopidEngineSystem* plant, const CoopidEngineSystem* model,
                                 const CoopidEngineRun* runs, CoopidEngineOut* outs, int n, int threads, char* err,
                                 int errlen) {
  if (model && (model->nq != plant->nq || model->nv != plant->nv || model->nu != plant->nu ||
                model->d != plant->d || model->ng != plant->ng)) {
    coopid::copy_error(err, errlen, "the controller's model does not have the plant's joints, inputs and grasps");
    return 1;
  }
  if (n <= 0) return 0;
  std::atomic<int> next{0};
  std::mutex failed;
  std::string reason;
  auto work = [&]() {
    try {
      coopid::Loop loop(*plant, model, runs[0]);  // one Pinocchio data per thread, for all its runs
      for (int i = next++; i < n; i = next++) loop.run(runs[i], outs[i]);
    } catch (const std::exception& e) {
      const std::lock_guard<std::mutex> lock(failed);
      if (reason.empty()) reason = e.what();
      next = n;
    }
  };
  const int k = std::max(1, std::min(threads, n));
  std::vector<std::thread> pool;
  for (int t = 1; t < k; ++t) pool.emplace_back(work);
  work();
  for (auto& t : pool) t.join();
  if (!reason.empty()) {
    coopid::copy_error(err, errlen, reason.c_str());
    return 1;
  }
  return 0;
}
