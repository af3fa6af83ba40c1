// Meshless deformation based on shape matching (Müller, Heidelberger, Teschner & Gross 2005,
// "Meshless deformations based on shape matching", SIGGRAPH): the points (the mesh's vertices;
// faces, if any, are only used for area masses) move in time, and each is pulled toward a goal
// position given by the best match of the rest shape to the current points.
//
// Goals, per cluster c (clusters.h; one cluster of every point by default) with weights
// w_i = m_i / k_i (m_i the point's mass, k_i the number of clusters holding it), rest centroid
// c0 = sum w p / W, q_i = p_i - c0, current centroid cm = sum w x / W, A_pq = sum w x q^T:
//   rigid:     g_i = R q_i + cm, R the closest proper rotation to A_pq (deform/rotation_fit.h,
//              reflection-safe), the paper's eq. 7;
//   linear:    g_i = (beta A + (1 - beta) R) q_i + cm, A = A_pq A_qq^+ + R N (A_qq = sum w q q^T,
//              ^+ its pseudo-inverse and N = I - A_qq^+ A_qq the projector on its null space, so
//              that planar and collinear clusters get the rotation across the missing
//              directions) divided by cbrt(det A) to keep the volume (paper, section 4.2); when
//              det A <= 0 (an inverted cluster) the goal is the rigid one;
//   quadratic: g_i = (beta Ã + (1 - beta) [R 0 0]) q̃_i + cm with q̃_i the 9 monomials
//              (u, u^2, u_x u_y, u_y u_z, u_z u_x) of u = q_i / s (s the cluster's rms radius,
//              so that the basis is scale-free), centred with the weights w, and
//              Ã = Ã_pq Ã_qq^+ + [s R 0 0] Ñ (section 4.3). Unlike the paper the quadratic
//              monomials are centred, so that a quadratic deformation of the rest shape is
//              reproduced exactly (the paper's uncentred basis has no constant term to absorb
//              the centroid's shift). No volume normalization in this mode.
// A point's goal g_i is the mean of its clusters' goals. With the weights w the goal forces
// m_i (g_i - x_i) of each cluster sum to zero (and their torques too in rigid mode), so linear
// momentum is conserved by every integrator, angular momentum by the symplectic one (below).
//
// Equation of motion of every unconstrained point (the same ODE for every integrator):
//   x' = v,  v' = omega^2 (g(x) - x) + gravity - damping v,  omega^2 = alpha / h0^2,
// h0 = time_step / substeps the nominal substep. So alpha (stiffness, in (0, 1]) is the paper's:
// at the nominal step the explicit schemes' goal term is the lecture's v += (alpha / h) (g - x),
// the velocity that reaches alpha of the way to the goal within one step; with alpha = 1, a body
// at rest reaches its goal in one symplectic step. Damping is a drag on the absolute velocity
// (1/s; it slows a moving body too, so momentum is conserved only with damping = 0).
// Integrators, per substep of length h = T / ceil(T / h0) <= h0 (h0 itself for whole frames;
// an interval T that is not a multiple of h0 is cut into equal shorter substeps):
//   explicit_euler:   x += h v_n; v += h a(x_n, v_n). Grows the wobble unless damped enough:
//                     a mode's amplitude changes by sqrt(1 - damping h + omega^2 h^2) per step
//                     (with the goal frozen), so it needs damping > omega^2 h = alpha / h0 at
//                     h0 (24 /s for the default alpha 0.1 at 240 Hz); undamped, the factor is
//                     sqrt(1 + alpha) (1.41 per step for alpha = 1; 1.049 for alpha = 0.1,
//                     i.e. e^476 over 10,000 steps). Hence never the default.
//   symplectic_euler: v += h a(x_n, v_n); x += h v_{n+1} (the paper's scheme; the default):
//                     stable for omega h < 2 (always, since alpha <= 1 at h0); undamped, the
//                     energy oscillates by O(omega h) without drift (-5% to +31% at the default
//                     alpha over 10,000 steps); angular momentum exact when the torques vanish.
//   implicit_euler:   backward Euler on the goal spring with the cluster's match frozen over
//                     the step: the rotation/deformation (R, A, Ã) of step n is kept but the
//                     centroid term follows x_{n+1}, i.e. g_{n+1} ~ g_n + cm(x_{n+1}) - cm(x_n).
//                     The resulting linear system is solved exactly (per point in closed form,
//                     the clusters' centroid velocities by a Jacobi iteration to rounding, a
//                     contraction of ratio < omega^2 h^2 / (1 + omega^2 h^2)); unconditionally
//                     stable for the spring (it damps the wobble, by a factor
//                     1 / sqrt(1 + omega^2 h^2) per step when undamped), first order.
//   rk4:              classical Runge-Kutta on the ODE (goals evaluated at every stage),
//                     fourth order; stable for omega h < 2.8, i.e. always at h0; undamped it
//                     loses energy by 1 - (omega h)^6 / 72 per step (13% over 10,000 default
//                     steps). Four goal evaluations per substep.
// Kinematic handles: the constrained vertices are moved, not simulated: over each solve they go
// linearly in time from where they were to their targets (pinned when the targets do not
// move), take part in every match with their masses, and meet their targets exactly at its end.
// Ground (optional): the plane y = ground_y; after every substep each unconstrained point below
// it is put on it, its normal velocity v_y < 0 becomes -restitution v_y and its tangential
// velocity loses min(|v_t|, friction (1 + restitution) |v_y|) (Coulomb friction of the contact
// impulse). Handles are not projected (their targets are obeyed).
//
// Solves (Deformer::solve):
//  - SolveOptions::drive Time: advance by drive.parameter seconds (>= 0, at most 10^6 substeps)
//    in ceil(T / h0) equal substeps (T = 0: no substep; the handles are put on their targets);
//    drive None (or any other kind): one frame of time_step seconds (`substeps` substeps).
//  - X: on the first solve of a state, the initial positions (velocities zero); pass the rest
//    positions to start at rest. Later solves ignore it. On exit: the positions.
//  - should_stop is polled between substeps (StopReason::Cancelled; the handles then stand where
//    the elapsed fraction of the interval put them).
//  - SolveReport: iterations = substeps run; energies = the goal energy after each substep
//    (bounded as kEnergyHistory), energy = the last: E = sum_i m_i |x_i - g_i|^2 / (M d^2),
//    M the total mass, d the rest bounding-box diagonal (0, to rounding, on a rigid motion of
//    the rest shape in rigid mode); stop_reason Direct; local_ms = the matches, global_ms = the
//    integration. The kinetic energy and the momenta: simulation_state().
// Masses are normalized to a total of 1 (only their ratios matter: every force is per mass).
// Single-threaded: the per-step cost is O(sum of the cluster sizes) with no allocation.
#pragma once

#include <Eigen/Core>
#include <memory>
#include <optional>

#include "common/status.h"
#include "deform/deformer.h"
#include "deform/methods.h"
#include "mesh/mesh.h"

namespace deform {

enum class Integrator { ExplicitEuler, SymplecticEuler, ImplicitEuler, Rk4 };
enum class MatchMode { Rigid, Linear, Quadratic };
enum class MassModel {
  Uniform,  ///< every point the same mass
  Area,     ///< the lumped barycentric area (triangle mesh) or volume (tet mesh) of the vertex
};

struct ShapeMatchingOptions {
  Integrator integrator = Integrator::SymplecticEuler;
  double time_step = 1.0 / 60;  ///< seconds of one frame (drive None), > 0
  int substeps = 4;             ///< substeps per frame, >= 1: h0 = time_step / substeps
  double alpha = 0.1;           ///< stiffness, (0, 1] (above)
  double beta = 0.5;            ///< linear/quadratic modes: share of the deformation, [0, 1]
  MatchMode mode = MatchMode::Rigid;
  int clusters = 1;                ///< overlapping regions (clusters.h), >= 1
  double cluster_overlap = 0.3;    ///< clusters.h's overlap, >= 0
  double damping = 1.0;            ///< drag, 1/s, >= 0
  double gravity = 0;              ///< acceleration along -y, mesh units / s^2 (negative: +y)
  std::optional<double> ground_y;  ///< the ground plane y = ground_y; none: no ground
  double restitution = 0;          ///< [0, 1]
  double friction = 0.5;           ///< Coulomb coefficient, >= 0
};

/// Per-point masses of a mesh, normalized to sum to 1. Area: barycentric lumped areas (volumes
/// for a tet mesh), each raised to at least 1e-3 of the mean so that a vertex in no (or only
/// degenerate) elements still has a mass.
/// Errors: InvalidArgument for Area on a mesh without faces (or tets), and the mass matrix's
/// (bad ids, non-finite positions).
Result<Eigen::VectorXd> shape_matching_masses(const Mesh& mesh, MassModel model);

/// Precomputes the clusters and their rest data for the points P.
/// @param[in] P        #P x 3 rest positions (a point cloud; a mesh's vertices)
/// @param[in] masses   #P positive masses (any scale: normalized here)
/// Errors: InvalidArgument for no points, non-finite positions, masses of the wrong size or not
/// finite and > 0, or options out of range (named).
Result<std::unique_ptr<Model>> make_shape_matching_model(const Eigen::MatrixX3d& P,
                                                         const Eigen::VectorXd& masses,
                                                         const ShapeMatchingOptions& options);

/// The simulation held by a solve state of a shape matching deformer (positions, velocities,
/// time), for snapshots and for measuring it. The pointers are into the state: valid while it
/// lives, their contents changed by its next solve or set_simulation_state; the figures are
/// computed when the view is made.
struct SimulationView {
  const Eigen::MatrixX3d* X = nullptr;  ///< #P x 3 positions
  const Eigen::MatrixX3d* V = nullptr;  ///< #P x 3 velocities (handles: their last motion)
  const Eigen::VectorXd* masses =
      nullptr;                ///< #P, summing to 1 (the deformer's: it must outlive its states)
  double time = 0;            ///< seconds simulated so far
  bool started = false;       ///< false until the first solve (or set_simulation_state)
  double kinetic_energy = 0;  ///< 1/2 sum m |v|^2 over every point
  Eigen::Vector3d momentum = Eigen::Vector3d::Zero();          ///< sum m v
  Eigen::Vector3d angular_momentum = Eigen::Vector3d::Zero();  ///< sum m x cross v (origin)
};

/// What `state` holds. Errors: InvalidArgument when it is not a shape matching state.
Result<SimulationView> simulation_state(const SolveState& state);

/// Replaces the simulation of `state` (restoring a snapshot, or starting from a moving pose).
/// Errors: InvalidArgument for a foreign state, sizes other than the deformer's #P x 3, or
/// non-finite values.
Status set_simulation_state(SolveState& state, const Eigen::MatrixX3d& X, const Eigen::MatrixX3d& V,
                            double time);

/// The registry entry of method `shape_matching` (drives "targets" and "time"; surfaces,
/// volumes and point clouds: a TriangleMesh without faces).
MethodSpec shape_matching_spec();

}  // namespace deform
