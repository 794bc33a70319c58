// The C interface of coopid's compiled engine (coopid/engine): the structures Python fills,
// field for field as coopid/engine/structs.py declares them, and the functions it calls
// through ctypes. Nothing here includes Pinocchio or Eigen.
#pragma once

// The library is compiled with -fvisibility=hidden: only these functions are exported.
#define COOPID_API __attribute__((visibility("default")))

extern "C" {

// How a run ended: coopid.status.Status has the same names and values (a test compares them).
enum CoopidStatus {
  COOPID_OK = 0,
  COOPID_GRASP_RESIDUAL = 1,   // the grasp residual stayed above divergence_residual after projection
  COOPID_NONFINITE_INPUT = 2,  // the controller returned a non-finite input
  COOPID_DIVERGED = 3,         // the state became non-finite or |v| > max_state in a step
  COOPID_SINGULAR = 4,         // singular closed-chain dynamics
  COOPID_CONTROLLER_ERROR = 5, // a controller called back into Python raised (it holds the error)
};

// The arrays a controller called back into Python reads and writes, owned by Python (row-major):
// before each call the engine writes the plant's state and terms at the sample into them, as
// coopid.dynamics.Terms holds them (rot: ng x 3 x 3, grasp_points: ng x 3); the controller
// writes the commanded and applied inputs (nu each) into u_cmd and u.
struct CoopidControlBuffers {
  double *q, *v, *M, *h, *Jc, *drift, *vrel, *perr, *G, *J_object, *drift_object, *J_base, *drift_base,
      *object_pose, *object_velocity, *base_pose, *base_velocity, *rot, *grasp_points, *u_cmd, *u;
};

// A controller in Python, called at time t with the buffers filled; nonzero when it failed (the
// run stops with COOPID_CONTROLLER_ERROR and Python raises the controller's error).
typedef int (*CoopidControlFn)(void* ctx, double t);

// A Pinocchio model joint by joint and frame by frame (coopid.engine.model.describe): the
// engine rebuilds it with Pinocchio's own Model::addJoint and Model::addFrame. Limits, damping
// and friction are not read by the algorithms the engine calls, so they are not copied.
struct CoopidModelDesc {
  int njoints;                  // joints after the universe
  const int* joint_type;        // njoints codes of coopid.engine.model.JOINT_TYPES
  const int* parent;            // njoints parent joint indices
  const double* axis;           // njoints x 3: the axis of unaligned joints
  const double* placement;      // njoints x 12: rotation (3 x 3, row-major), translation
  const double* inertia;        // njoints x 10: Pinocchio's dynamic parameters (m, m c, I)
  const char* joint_names;      // njoints names, each ending in '\0'
  int nframes;                  // frames after the universe frame
  const int* frame_joint;       // nframes parent joints
  const int* frame_parent;      // nframes parent frames
  const int* frame_type;        // nframes pinocchio.FrameType values
  const double* frame_placement;  // nframes x 12
  const double* frame_inertia;    // nframes x 10
  const char* frame_names;      // nframes names, each ending in '\0'
  int nv;
  const double* armature;       // nv (added to M by crba)
  const double* gravity;        // 6: linear, angular
};

// One system: its model and the index sets and frames the step reads (coopid/engine/structs.py
// fills it from a coopid System).
struct CoopidEngineSystem {
  const void* model;      // from coopid_engine_model_load
  int nq, nv, nu, ng, na, d, spatial, flying;
  const int* axes;        // d spatial-vector components kept (0..5, linear first)
  const int* ee_frame;    // ng end-effector frames
  const int* obj_frame;   // ng object grasp frames
  int object_frame, base_frame;
  const double* S;        // nu x nv actuation map, row-major
  int n_arm;              // arm joints (the posture task's)
  const int* arm_q;
  const int* arm_v;
  const int* arm_root;    // na first joint of each arm
  int n_vector;           // 1-DoF joints: q[iq] += theta[iv]
  const int* vector_qv;   // n_vector x (iq, iv)
  int n_planar;           // planar joints: coopid's SE(2) exponential
  const int* planar_qv;   // n_planar x (iq, iv)
  int n_other;            // other joints (free-flyer, ...): Pinocchio's integrate / dIntegrate
  const int* other;       // n_other x (iq, nq, iv, nv)
};

// One run: the integrator's settings, the controller's and the trajectory samples.
struct CoopidEngineRun {
  int n_steps;
  int hold;               // steps between controller samples; 0: continuous (every stage)
  int record;             // 1: every SimulationResult array; 0: only the errors (fitness)
  int station_keeping;    // errors also hold the base pose error (record == 0)
  double dt, projection_tolerance, divergence_residual, max_state, bg_kp, bg_kd;
  const double* q0;
  const double* v0;
  const double* kp;       // d
  const double* kd;       // d
  const double* base_kp;  // d
  const double* base_kd;  // d
  const double* limit;    // nu
  const double* base_hold;  // pose vector (3 or 7) the flying base holds
  int squeeze_mode;       // 1: scalar squeeze between two grasps, 0: internal_object
  double squeeze;
  const double* internal_object;  // nc, object axes
  int split;              // 0 minimum-norm, 1 equal shares
  int posture;            // posture task of redundant arms
  double kp_posture, kd_posture;
  const double* posture_q;  // n_arm
  int traj_stride;        // samples per step: 1 (t_k), or 3 (t_k, t_k + dt/2, t_k + dt)
  const double* traj_pose;  // (n_steps * stride + 1) x pose size
  const double* traj_vel;   // ... x d
  const double* traj_acc;   // ... x d
  CoopidControlFn control;  // non-null: this controller instead of the CooperativeController's
  void* control_ctx;        // its first argument
  const CoopidControlBuffers* control_buffers;  // what it reads and writes
  // the plant's passive joint torques, -damping v - friction tanh(v / friction_eps) (coopid.plant);
  // null: none
  const double* damping;   // nv [N m s/rad]
  const double* friction;  // nv [N m]
  double friction_eps;     // [rad/s]
  int delay;               // the plant's actuation delay [control periods]: the input applied at a sample
                           // is the one computed `delay` samples before (zero before the first)
  // the plant's pushes (coopid.disturbances.Push): push_frame[i] is pushed by push_wrench[i*d..]
  // (world axes, at the frame's origin) over the integration steps starting in
  // [push_start[i], push_end[i]) [s]
  int n_push;
  const int* push_frame;
  const double* push_wrench;
  const double* push_start;
  const double* push_end;
  // the plant's measurement noise: row j (2 nv: the tangent of q, then v) is added to the state
  // the controller reads at control sample j; null: none (coopid.disturbances.noise_draws)
  const double* noise;
  int noise_rows;
  const double* quantum;  // nu: the applied input is quantum * round(u / quantum) where > 0; null: none
};

// What a run returns (arrays of n_steps + 1 rows, the first `rows` filled).
struct CoopidEngineOut {
  double *q, *v, *object_pose, *object_velocity, *base_pose, *base_velocity, *joint_torque,
      *commanded_torque, *grasp_wrench, *motion_wrench, *internal_wrench, *base_wrench,
      *constraint_residual, *velocity_residual, *momentum, *kinetic_energy;
  double* errors;         // (n_steps + 1) x n_vars absolute errors (record == 0), or null
  int rows;               // samples filled
  int status;             // a CoopidStatus
  int fail_step;          // sample at which it stopped (-1 when it did not)
  int projections;
  int rank_deficient;     // controller calls solved by damped least squares
  double residual;        // COOPID_GRASP_RESIDUAL: the residual
};

// A model from its description; null on error (the reason in err).
COOPID_API void* coopid_engine_model_load(const CoopidModelDesc* desc, char* err, int errlen);
COOPID_API void coopid_engine_model_free(void* model);
// nq, nv, njoints, nframes
COOPID_API void coopid_engine_model_dims(const void* model, int* out);
// The model's M (nv x nv, both triangles) and h at (q, v), and the placement of every frame
// (nframes + 1) x 12 (rotation row-major, translation): what Python checks it against.
COOPID_API int coopid_engine_model_check(const void* model, const double* q, const double* v, double* M, double* h,
                              double* frames, char* err, int errlen);

// n closed-loop runs (runs[i] into outs[i]) of the plant `plant` under a CooperativeController
// whose nominal model is `model` (null: the plant itself), on `threads` threads (each with its
// own Pinocchio data, taking the next run when it is done). The runs must share their record and
// station_keeping settings. Nonzero on error (the reason in err).
COOPID_API int coopid_engine_run(const CoopidEngineSystem* plant, const CoopidEngineSystem* model,
                      const CoopidEngineRun* runs, CoopidEngineOut* outs, int n, int threads, char* err,
                      int errlen);

// The fitness rollouts of P individuals: the settings of `run` (record 0) with individual i's gains
// in row i of kp, kd, base_kp, base_kd (P x d each, row-major), its absolute errors into
// errors + i (n_steps + 1) n_vars (filled by the caller with NaN), and its rows, status, fail_step,
// projections, rank_deficient and residual into entry i of those arrays; on `threads` threads.
COOPID_API int coopid_engine_run_gains(const CoopidEngineSystem* plant, const CoopidEngineSystem* model,
                            const CoopidEngineRun* run, int P, const double* kp, const double* kd,
                            const double* base_kp, const double* base_kd, double* errors, int n_vars, int* rows,
                            int* status, int* fail_step, int* projections, int* rank_deficient, double* residual,
                            int threads, char* err, int errlen);
}
