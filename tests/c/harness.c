/*
 * C harness of liburvm: drives the library through include/urvm.h only.
 *
 *  1. the Sec. 4 case study (robust-task-priority, dexterous, dexterous-strict)
 *     three ways: a C RK4 loop over urvm_resolver_begin_step/_rates, the
 *     simulation handle, and the per-step urvm_resolver_step (Euler); checks
 *     the figures the Rust tests check and that they equal the CLI's
 *     (`urvm simulate --summary-csv`) to 1e-12;
 *  2. Jacobians, dJ_p/dq_k and the mobility gradient against finite
 *     differences, the weighted pseudoinverse against its closed form;
 *  3. every function with NULL pointers, wrong lengths, NaN/Inf, bad
 *     parameters, freed and foreign handles: status and message;
 *  4. 10,000 handles (1,250 of each of the 8 kinds) created and freed;
 *  5. two handles in two threads equal the single-threaded results;
 *  6. the dynamics, the controller and the closed loop of Fig. 3
 *     (harness_dynamics.c), the closed loop also against the CLI, and the
 *     vehicle-side control loop on a plant integrated in C.
 *
 * usage: urvm_harness --cli PATH/TO/urvm [--dt DT]
 *   --dt  step of the case study (default 1e-3, the paper's); a coarser step
 *         makes the run under valgrind shorter, and the figure thresholds,
 *         which are the paper's at 1 ms, are then not checked.
 */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <pthread.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "check.h"
#include "urvm.h"

int g_checks = 0;
int g_failures = 0;

#define N 6 /* n_dof of the paper's URVM */

const char *g_cli = NULL;
double g_dt = 1e-3;
static const double T_END = 12.0; /* 10 s segment + 2 s hold, as the CLI */

/* ------------------------------------------------------------------------ */
/* Figures of merit of a run, computed in C exactly as History::summary does. */

typedef struct {
  UrvmSummary s;
  size_t rows;
  double x0, y0, psi0;
  double prev_qdot[URVM_MAX_DOF];
  double prev_gk;
  double max_rho_end; /* largest rho from t = 10 s on */
  size_t n;
} Figures;

static void figures_init(Figures *f, size_t n) {
  memset(f, 0, sizeof *f);
  f->s.struct_size = sizeof f->s;
  f->s.min_rho = INFINITY;
  f->n = n;
}

static void figures_push(Figures *f, double t, const double *q, const double *qdot,
                         const UrvmDiagnostics *d) {
  UrvmSummary *s = &f->s;
  if (f->rows == 0) {
    f->x0 = q[0];
    f->y0 = q[1];
    f->psi0 = q[2];
  }
  double err = sqrt(d->ep[0] * d->ep[0] + d->ep[1] * d->ep[1]);
  double dx = q[0] - f->x0, dy = q[1] - f->y0;
  double disp = sqrt(dx * dx + dy * dy);
  if (d->rho < s->min_rho) {
    s->min_rho = d->rho;
    s->min_rho_time = t;
  }
  s->max_ee_error = fmax(s->max_ee_error, err);
  s->max_abs_yaw = fmax(s->max_abs_yaw, fabs(q[2] - f->psi0));
  s->max_vehicle_displacement = fmax(s->max_vehicle_displacement, disp);
  if (t <= 1.0 + 1e-9) s->vehicle_displacement_1s = disp;
  for (size_t j = 3; j < f->n; j++) s->max_arm_speed = fmax(s->max_arm_speed, fabs(qdot[j]));
  double gk = d->gamma * d->k;
  if (f->rows > 0) {
    for (size_t j = 0; j < f->n; j++)
      s->max_qdot_jump = fmax(s->max_qdot_jump, fabs(qdot[j] - f->prev_qdot[j]));
    s->gamma_k_variation += fabs(gk - f->prev_gk);
  }
  if (t >= 10.0) f->max_rho_end = fmax(f->max_rho_end, d->rho);
  memcpy(f->prev_qdot, qdot, f->n * sizeof(double));
  f->prev_gk = gk;
  s->final_rho = d->rho;
  s->final_vehicle_displacement = disp;
  s->duration = t;
  f->rows++;
}

static const struct {
  const char *name;
  size_t offset;
} FIELDS[] = {
    {"duration", offsetof(UrvmSummary, duration)},
    {"min_rho", offsetof(UrvmSummary, min_rho)},
    {"min_rho_time", offsetof(UrvmSummary, min_rho_time)},
    {"final_rho", offsetof(UrvmSummary, final_rho)},
    {"max_ee_error", offsetof(UrvmSummary, max_ee_error)},
    {"final_vehicle_displacement", offsetof(UrvmSummary, final_vehicle_displacement)},
    {"max_vehicle_displacement", offsetof(UrvmSummary, max_vehicle_displacement)},
    {"vehicle_displacement_1s", offsetof(UrvmSummary, vehicle_displacement_1s)},
    {"max_abs_yaw", offsetof(UrvmSummary, max_abs_yaw)},
    {"max_arm_speed", offsetof(UrvmSummary, max_arm_speed)},
    {"max_qdot_jump", offsetof(UrvmSummary, max_qdot_jump)},
    {"gamma_k_variation", offsetof(UrvmSummary, gamma_k_variation)},
};
#define N_FIELDS (sizeof FIELDS / sizeof FIELDS[0])

static double field(const UrvmSummary *s, size_t i) {
  double v;
  memcpy(&v, (const char *)s + FIELDS[i].offset, sizeof v);
  return v;
}

/* Agreement statistics over all comparisons. */
static int g_compared = 0, g_bit_equal = 0;
static double g_max_diff = 0.0;

void compare_summaries_n(const char *what, const double *a, const double *b,
                         const char *const *names, size_t n) {
  for (size_t i = 0; i < n; i++) {
    double diff = fabs(a[i] - b[i]);
    g_compared++;
    if (a[i] == b[i]) g_bit_equal++;
    if (diff > g_max_diff) g_max_diff = diff;
    CHECK(diff <= 1e-12, "%s: %s differs: %.17g vs %.17g (|d| = %.3g)", what, names[i], a[i],
          b[i], diff);
  }
}

static void compare_summaries(const char *what, const UrvmSummary *a, const UrvmSummary *b) {
  for (size_t i = 0; i < N_FIELDS; i++) {
    double x = field(a, i), y = field(b, i);
    double diff = fabs(x - y);
    g_compared++;
    if (x == y) g_bit_equal++;
    if (diff > g_max_diff) g_max_diff = diff;
    CHECK(diff <= 1e-12, "%s: %s differs: %.17g vs %.17g (|d| = %.3g)", what, FIELDS[i].name, x,
          y, diff);
  }
}

/* Run the CLI and parse its --summary-csv output. */
static int cli_summary(const char *scheme, const char *integrator, UrvmSummary *out) {
  char cmd[1024];
  snprintf(cmd, sizeof cmd, "'%s' simulate --scheme %s --integrator %s --dt %.17g --summary-csv",
           g_cli, scheme, integrator, g_dt);
  FILE *p = popen(cmd, "r");
  if (!p) return 0;
  memset(out, 0, sizeof *out);
  char line[256];
  size_t found = 0;
  while (fgets(line, sizeof line, p)) {
    char *comma = strchr(line, ',');
    if (!comma) continue;
    *comma = '\0';
    for (size_t i = 0; i < N_FIELDS; i++) {
      if (strcmp(line, FIELDS[i].name) == 0) {
        double v = strtod(comma + 1, NULL);
        memcpy((char *)out + FIELDS[i].offset, &v, sizeof v);
        found++;
      }
    }
  }
  int rc = pclose(p);
  return rc == 0 && found == N_FIELDS;
}

/* ------------------------------------------------------------------------ */
/* The case study through the API. */

typedef struct {
  const UrvmModel *model;
  uint32_t scheme;
  Figures fig;
  double q_final[N];
  int ok;
} Run;

static UrvmResolver *make_resolver(const UrvmModel *model, uint32_t scheme) {
  UrvmResolverParams rp = {sizeof rp};
  UrvmResolver *r = NULL;
  if (urvm_resolver_params_default(&rp, 3) != URVM_STATUS_OK) return NULL;
  rp.scheme = scheme;
  if (urvm_resolver_create(model, &rp, &r) != URVM_STATUS_OK) return NULL;
  return r;
}

/* The kinematic loop with RK4, written in C over begin_step/rates exactly as
 * KinematicLoop::step_with does it in Rust. Thread-safe: own handles. */
static void run_rk4(Run *run) {
  int ok = 1;
  UrvmTrajectory *traj = NULL;
  UrvmResolver *r = make_resolver(run->model, run->scheme);
  ok &= r != NULL;
  ok &= urvm_trajectory_create_paper(run->model, 10.0, &traj) == URVM_STATUS_OK;
  double q[N], tmp[N], k1[N], k2[N], k3[N], k4[N];
  double p0[2], v0[2], a0[2], ph[2], vh[2], ah[2], p1[2], v1[2], a1[2];
  UrvmDiagnostics d = {sizeof d};
  ok &= urvm_model_initial_state(run->model, q, N) == URVM_STATUS_OK;
  figures_init(&run->fig, N);
  const double dt = g_dt;
  const long steps = lround(T_END / dt);
  for (long i = 0; ok && i < steps; i++) {
    double t = (double)i * dt;
    ok &= urvm_trajectory_sample(traj, t, p0, 2, v0, 2, a0, 2) == URVM_STATUS_OK;
    ok &= urvm_resolver_begin_step(r, q, N, dt) == URVM_STATUS_OK;
    ok &= urvm_resolver_rates(r, q, N, p0, 2, v0, 2, k1, N, &d) == URVM_STATUS_OK;
    figures_push(&run->fig, t, q, k1, &d);
    ok &= urvm_trajectory_sample(traj, t + 0.5 * dt, ph, 2, vh, 2, ah, 2) == URVM_STATUS_OK;
    ok &= urvm_trajectory_sample(traj, t + dt, p1, 2, v1, 2, a1, 2) == URVM_STATUS_OK;
    for (int j = 0; j < N; j++) tmp[j] = q[j] + 0.5 * dt * k1[j];
    ok &= urvm_resolver_rates(r, tmp, N, ph, 2, vh, 2, k2, N, NULL) == URVM_STATUS_OK;
    for (int j = 0; j < N; j++) tmp[j] = q[j] + 0.5 * dt * k2[j];
    ok &= urvm_resolver_rates(r, tmp, N, ph, 2, vh, 2, k3, N, NULL) == URVM_STATUS_OK;
    for (int j = 0; j < N; j++) tmp[j] = q[j] + dt * k3[j];
    ok &= urvm_resolver_rates(r, tmp, N, p1, 2, v1, 2, k4, N, NULL) == URVM_STATUS_OK;
    for (int j = 0; j < N; j++) q[j] += dt / 6.0 * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j]);
  }
  /* Final row: evaluated, not integrated. */
  double t = (double)steps * dt;
  ok &= urvm_trajectory_sample(traj, t, p0, 2, v0, 2, a0, 2) == URVM_STATUS_OK;
  ok &= urvm_resolver_begin_step(r, q, N, dt) == URVM_STATUS_OK;
  ok &= urvm_resolver_rates(r, q, N, p0, 2, v0, 2, k1, N, &d) == URVM_STATUS_OK;
  figures_push(&run->fig, t, q, k1, &d);
  memcpy(run->q_final, q, sizeof q);
  ok &= urvm_resolver_free(r) == URVM_STATUS_OK;
  ok &= urvm_trajectory_free(traj) == URVM_STATUS_OK;
  run->ok = ok;
}

/* The per-step API: urvm_resolver_step integrates its own reference (Euler).
 * The measurement fed back is the reference (perfect tracking), optionally
 * with URVM_STEP_RESET_REFERENCE on every step, which must not change it. */
static int run_step_api(const UrvmModel *model, uint32_t scheme, uint32_t flags, Figures *fig,
                        double *q_final) {
  int ok = 1;
  UrvmTrajectory *traj = NULL;
  UrvmResolver *r = make_resolver(model, scheme);
  ok &= r != NULL;
  ok &= urvm_trajectory_create_paper(model, 10.0, &traj) == URVM_STATUS_OK;
  double q[N], qdot[N], p[2], v[2], a[2];
  UrvmDiagnostics d = {sizeof d};
  ok &= urvm_model_initial_state(model, q, N) == URVM_STATUS_OK;
  figures_init(fig, N);
  const long steps = lround(T_END / g_dt);
  for (long i = 0; ok && i <= steps; i++) {
    double t = (double)i * g_dt;
    double before[N];
    memcpy(before, q, sizeof q);
    ok &= urvm_trajectory_sample(traj, t, p, 2, v, 2, a, 2) == URVM_STATUS_OK;
    /* q is both the measurement and the output q_d (in place). */
    ok &= urvm_resolver_step(r, q, N, p, 2, v, 2, g_dt, flags, qdot, N, q, N, &d) ==
          URVM_STATUS_OK;
    figures_push(fig, t, before, qdot, &d);
    if (i == steps) memcpy(q_final, before, sizeof before);
  }
  ok &= urvm_resolver_free(r) == URVM_STATUS_OK;
  ok &= urvm_trajectory_free(traj) == URVM_STATUS_OK;
  return ok;
}

static int run_simulation_handle(const UrvmModel *model, uint32_t scheme, UrvmSummary *out) {
  int ok = 1;
  UrvmResolverParams rp = {sizeof rp};
  UrvmSimulationParams sp = {sizeof sp};
  UrvmTrajectory *traj = NULL;
  UrvmSimulation *sim = NULL;
  ok &= urvm_resolver_params_default(&rp, 3) == URVM_STATUS_OK;
  rp.scheme = scheme;
  ok &= urvm_simulation_params_default(&sp, 3) == URVM_STATUS_OK;
  sp.dt = g_dt;
  ok &= urvm_trajectory_create_paper(model, 10.0, &traj) == URVM_STATUS_OK;
  ok &= urvm_simulation_create(model, &rp, traj, &sp, &sim) == URVM_STATUS_OK;
  /* One step by hand, then run to the end in two pieces. */
  UrvmDiagnostics d = {sizeof d};
  ok &= urvm_simulation_step(sim, &d) == URVM_STATUS_OK;
  ok &= urvm_simulation_run(sim, 5.0) == URVM_STATUS_OK;
  ok &= urvm_simulation_run(sim, T_END) == URVM_STATUS_OK;
  double t = -1.0, q[N], qdot[N];
  ok &= urvm_simulation_get_state(sim, &t, q, N, qdot, N) == URVM_STATUS_OK;
  CHECK(fabs(t - T_END) < 1e-9, "simulation time %.17g", t);
  out->struct_size = sizeof *out;
  ok &= urvm_simulation_summary(sim, out) == URVM_STATUS_OK;
  /* reset, run again: same summary */
  UrvmSummary again = {sizeof again};
  ok &= urvm_simulation_reset(sim) == URVM_STATUS_OK;
  ok &= urvm_simulation_run(sim, T_END) == URVM_STATUS_OK;
  ok &= urvm_simulation_summary(sim, &again) == URVM_STATUS_OK;
  compare_summaries("simulation after reset", out, &again);
  ok &= urvm_simulation_free(sim) == URVM_STATUS_OK;
  ok &= urvm_trajectory_free(traj) == URVM_STATUS_OK;
  return ok;
}

static void check_paper_figures(const char *name, const Figures *f) {
  const UrvmSummary *s = &f->s;
  CHECK(s->max_ee_error < 1e-6, "%s: max end-effector error %.3g m", name, s->max_ee_error);
  CHECK(s->max_abs_yaw < 1e-5, "%s: max |yaw| %.3g rad", name, s->max_abs_yaw);
  if (strcmp(name, "robust-task-priority") == 0) {
    CHECK(f->max_rho_end < 0.05, "%s: rho after 10 s up to %.4f (expected near-singular)", name,
          f->max_rho_end);
  } else {
    CHECK(s->min_rho >= 1.0, "%s: min rho %.4f", name, s->min_rho);
    CHECK(fabs(s->final_rho - 1.3) < 0.05, "%s: final rho %.4f", name, s->final_rho);
  }
}

static void test_case_study(const UrvmModel *model, Run single[3]) {
  const char *names[3] = {"robust-task-priority", "dexterous", "dexterous-strict"};
  for (int i = 0; i < 3; i++) {
    uint32_t scheme = 99;
    OK(urvm_scheme_from_name(names[i], &scheme));
    const char *back = NULL;
    OK(urvm_scheme_name(scheme, &back));
    CHECK(back && strcmp(back, names[i]) == 0, "scheme name round trip %s", names[i]);

    /* RK4 loop in C */
    Run *run = &single[i];
    run->model = model;
    run->scheme = scheme;
    run_rk4(run);
    CHECK(run->ok, "%s: RK4 loop through the API failed: %s", names[i], urvm_last_error_message());
    if (g_dt == 1e-3) check_paper_figures(names[i], &run->fig);

    UrvmSummary cli;
    int have_cli = cli_summary(names[i], "rk4", &cli);
    CHECK(have_cli, "%s: running the CLI '%s' failed", names[i], g_cli);
    if (have_cli) compare_summaries(names[i], &run->fig.s, &cli);

    /* the simulation handle */
    UrvmSummary sim;
    CHECK(run_simulation_handle(model, scheme, &sim), "%s: simulation handle failed: %s",
          names[i], urvm_last_error_message());
    if (have_cli) compare_summaries(names[i], &sim, &cli);

    /* the per-step API (Euler), with and without resetting to the measurement */
    Figures e0, e1;
    double qf0[N], qf1[N];
    CHECK(run_step_api(model, scheme, 0, &e0, qf0), "%s: step API failed: %s", names[i],
          urvm_last_error_message());
    CHECK(run_step_api(model, scheme, URVM_STEP_RESET_REFERENCE, &e1, qf1),
          "%s: step API (reset) failed: %s", names[i], urvm_last_error_message());
    compare_summaries("step API with and without reset", &e0.s, &e1.s);
    CHECK(memcmp(qf0, qf1, sizeof qf0) == 0, "%s: reset flag changed the final state", names[i]);
    UrvmSummary cli_euler;
    int have_euler = cli_summary(names[i], "euler", &cli_euler);
    CHECK(have_euler, "%s: CLI (euler) failed", names[i]);
    if (have_euler) compare_summaries(names[i], &e0.s, &cli_euler);
    /* Euler's end-effector error is first order in dt: small, not 1e-6. */
    CHECK(g_dt != 1e-3 || e0.s.max_ee_error < 1e-4, "%s: Euler step API ee error %.3g", names[i],
          e0.s.max_ee_error);

    printf("%-22s rk4: min rho %.6f, final rho %.6f, max ee err %.3e m, max |yaw| %.3e rad\n",
           names[i], run->fig.s.min_rho, run->fig.s.final_rho, run->fig.s.max_ee_error,
           run->fig.s.max_abs_yaw);
  }
}

/* ------------------------------------------------------------------------ */
/* Finite differences. */

static void test_finite_differences(const UrvmModel *model) {
  const double q0[N] = {0.3, -0.2, 0.4, 0.1, -0.7, 1.2};
  const double h = 1e-6;
  double jp[2 * N], ja[5 * N], q[N], fp[3], fm[3];
  OK(urvm_primary_jacobian(model, q0, N, jp, 2 * N));
  OK(urvm_collective_jacobian(model, q0, N, ja, 5 * N));
  double worst_jp = 0, worst_djp = 0, worst_grad = 0;
  for (int k = 0; k < N; k++) {
    memcpy(q, q0, sizeof q);
    q[k] = q0[k] + h;
    OK(urvm_forward_kinematics(model, q, N, fp, 3));
    q[k] = q0[k] - h;
    OK(urvm_forward_kinematics(model, q, N, fm, 3));
    for (int r = 0; r < 2; r++) {
      double fd = (fp[r] - fm[r]) / (2 * h);
      worst_jp = fmax(worst_jp, fabs(fd - jp[r * N + k]));
      CHECK(ja[r * N + k] == jp[r * N + k], "J_a row %d differs from J_p", r);
    }
  }
  for (int r = 2; r < 5; r++)
    for (int c = 0; c < N; c++)
      CHECK(ja[r * N + c] == (c == r - 2 ? 1.0 : 0.0), "J_s part of J_a at (%d,%d)", r, c);
  CHECK(worst_jp < 1e-8, "J_p vs finite differences: %.3g", worst_jp);

  /* dJ_p/dq_k */
  for (int k = 0; k < N; k++) {
    double d[2 * N], jpp[2 * N], jpm[2 * N];
    OK(urvm_primary_jacobian_derivative(model, q0, N, (size_t)k, d, 2 * N));
    memcpy(q, q0, sizeof q);
    q[k] = q0[k] + h;
    OK(urvm_primary_jacobian(model, q, N, jpp, 2 * N));
    q[k] = q0[k] - h;
    OK(urvm_primary_jacobian(model, q, N, jpm, 2 * N));
    for (int e = 0; e < 2 * N; e++)
      worst_djp = fmax(worst_djp, fabs((jpp[e] - jpm[e]) / (2 * h) - d[e]));
  }
  CHECK(worst_djp < 1e-8, "dJ_p/dq vs finite differences: %.3g", worst_djp);

  /* mobility gradient */
  double g[N];
  UrvmMobility mob = {sizeof mob}, mp = {sizeof mp}, mm = {sizeof mm};
  OK(urvm_mobility_gradient(model, q0, N, g, N, &mob));
  OK(urvm_mobility_gradient(model, q0, N, g, N, NULL));
  for (int k = 0; k < N; k++) {
    memcpy(q, q0, sizeof q);
    q[k] = q0[k] + h;
    OK(urvm_mobility_index(model, q, N, &mp));
    q[k] = q0[k] - h;
    OK(urvm_mobility_index(model, q, N, &mm));
    worst_grad = fmax(worst_grad, fabs((mp.rho - mm.rho) / (2 * h) - g[k]));
  }
  CHECK(worst_grad < 1e-8, "mobility gradient vs finite differences: %.3g", worst_grad);
  CHECK(fabs(mob.rho - mob.arm) < 1e-12 * fmax(1.0, mob.rho), "rho %.17g vs arm form %.17g",
        mob.rho, mob.arm);
  CHECK(mob.normalized > 0 && mob.normalized <= 1.0 &&
            fabs(mob.normalized - mob.rho / pow(mob.sigma_max, 5)) < 1e-14,
        "normalised index %.17g", mob.normalized);
  CHECK(mob.sigma_min > 0 && mob.sigma_min <= mob.sigma_max, "singular values");

  /* weighted pseudoinverse of J_p with the paper's weights vs Eq. 20 in C */
  const double winv[N] = {0.1, 0.1, 1e-8, 1, 1, 1};
  double pinv[N * 2];
  OK(urvm_weighted_pinv(jp, 2, N, 2 * N, winv, N, 1e-14, pinv, 2 * N));
  double gm[2][2] = {{0, 0}, {0, 0}};
  for (int a = 0; a < 2; a++)
    for (int b = 0; b < 2; b++)
      for (int c = 0; c < N; c++) gm[a][b] += jp[a * N + c] * winv[c] * jp[b * N + c];
  double det = gm[0][0] * gm[1][1] - gm[0][1] * gm[1][0];
  double gi[2][2] = {{gm[1][1] / det, -gm[0][1] / det}, {-gm[1][0] / det, gm[0][0] / det}};
  double worst_pinv = 0, worst_id = 0;
  for (int c = 0; c < N; c++)
    for (int b = 0; b < 2; b++) {
      double v = winv[c] * (jp[0 * N + c] * gi[0][b] + jp[1 * N + c] * gi[1][b]);
      worst_pinv = fmax(worst_pinv, fabs(v - pinv[c * 2 + b]));
    }
  for (int a = 0; a < 2; a++)
    for (int b = 0; b < 2; b++) {
      double s = 0;
      for (int c = 0; c < N; c++) s += jp[a * N + c] * pinv[c * 2 + b];
      worst_id = fmax(worst_id, fabs(s - (a == b)));
    }
  CHECK(worst_pinv < 1e-12, "weighted pinv vs Eq. 20: %.3g", worst_pinv);
  CHECK(worst_id < 1e-12, "J J_w^+ = I: %.3g", worst_id);
  printf("finite differences: J_p %.2e, dJ_p/dq %.2e, grad rho %.2e; pinv vs Eq. 20 %.2e\n",
         worst_jp, worst_djp, worst_grad, worst_pinv);
}

/* ------------------------------------------------------------------------ */
/* Errors. */

static void test_errors(void) {
  const double nan = NAN, inf = INFINITY;
  UrvmModelParams mp = {sizeof mp};
  UrvmModel *m = NULL;
  OK(urvm_model_params_default(&mp));
  OK(urvm_model_create(&mp, &m));
  double q[N], q_nan[N], out[5 * N], pose[3];
  OK(urvm_model_initial_state(m, q, N));
  memcpy(q_nan, q, sizeof q);
  q_nan[4] = nan;
  double q_inf[N];
  memcpy(q_inf, q, sizeof q);
  q_inf[0] = inf;
  size_t n = 0;
  int local = 0;
  UrvmModel *garbage = (UrvmModel *)&local;  /* maps, but is not a handle */
  UrvmModel *wild = (UrvmModel *)(uintptr_t)0x10; /* maps to nothing */

  /* utility functions */
  CHECK(strcmp(urvm_version(), URVM_VERSION_STRING) == 0, "urvm_version %s vs header %s",
        urvm_version(), URVM_VERSION_STRING);
  CHECK(strcmp(urvm_status_name(URVM_STATUS_NON_FINITE), "URVM_STATUS_NON_FINITE") == 0, "name");
  CHECK(strcmp(urvm_status_name(12345), "URVM_STATUS_UNKNOWN") == 0, "unknown status name");
  EXPECT(URVM_STATUS_NULL_POINTER, urvm_live_handle_count(NULL));

  /* model */
  EXPECT(URVM_STATUS_NULL_POINTER, urvm_model_params_default(NULL));
  UrvmModelParams bad = mp;
  bad.struct_size = 0;
  EXPECT(URVM_STATUS_VERSION_MISMATCH, urvm_model_params_default(&bad));
  UrvmModel *m2 = (UrvmModel *)&local;
  EXPECT(URVM_STATUS_VERSION_MISMATCH, urvm_model_create(&bad, &m2));
  EXPECT(URVM_STATUS_NULL_POINTER, urvm_model_create(NULL, &m2));
  CHECK(m2 == NULL, "a failed create sets *out to NULL");
  EXPECT(URVM_STATUS_NULL_POINTER, urvm_model_create(&mp, NULL));
  bad = mp;
  bad.n_links = 0;
  EXPECT(URVM_STATUS_INVALID_PARAMETER, urvm_model_create(&bad, &m2));
  bad.n_links = URVM_MAX_LINKS + 1;
  EXPECT(URVM_STATUS_INVALID_PARAMETER, urvm_model_create(&bad, &m2));
  bad = mp;
  bad.r = nan;
  EXPECT(URVM_STATUS_NON_FINITE, urvm_model_create(&bad, &m2));
  bad = mp;
  bad.links[1] = inf;
  EXPECT(URVM_STATUS_NON_FINITE, urvm_model_create(&bad, &m2));
  bad = mp;
  bad.links[2] = -1.0;
  EXPECT(URVM_STATUS_INVALID_PARAMETER, urvm_model_create(&bad, &m2));
  bad = mp;
  bad.r = -0.5;
  EXPECT(URVM_STATUS_INVALID_PARAMETER, urvm_model_create(&bad, &m2));

  EXPECT(URVM_STATUS_NULL_POINTER, urvm_model_n_dof(NULL, &n));
  EXPECT(URVM_STATUS_NULL_POINTER, urvm_model_n_dof(m, NULL));
  EXPECT(URVM_STATUS_INVALID_HANDLE, urvm_model_n_dof(garbage, &n));
  EXPECT(URVM_STATUS_INVALID_HANDLE, urvm_model_n_dof(wild, &n));
  OK(urvm_model_n_dof(m, &n));
  CHECK(n == N, "n_dof %zu", n);
  EXPECT(URVM_STATUS_NULL_POINTER, urvm_model_initial_state(NULL, q, N));
  EXPECT(URVM_STATUS_NULL_POINTER, urvm_model_initial_state(m, NULL, N));
  EXPECT(URVM_STATUS_DIMENSION_MISMATCH, urvm_model_initial_state(m, out, N - 1));

  /* kinematics */
  EXPECT(URVM_STATUS_NULL_POINTER, urvm_forward_kinematics(NULL, q, N, pose, 3));
  EXPECT(URVM_STATUS_NULL_POINTER, urvm_forward_kinematics(m, NULL, N, pose, 3));
  EXPECT(URVM_STATUS_NULL_POINTER, urvm_forward_kinematics(m, q, N, NULL, 3));
  EXPECT(URVM_STATUS_DIMENSION_MISMATCH, urvm_forward_kinematics(m, q, N + 1, pose, 3));
  EXPECT(URVM_STATUS_DIMENSION_MISMATCH, urvm_forward_kinematics(m, q, N, pose, 2));
  EXPECT(URVM_STATUS_NON_FINITE, urvm_forward_kinematics(m, q_nan, N, pose, 3));
  EXPECT(URVM_STATUS_NON_FINITE, urvm_forward_kinematics(m, q_inf, N, pose, 3));
  EXPECT(URVM_STATUS_INVALID_HANDLE, urvm_forward_kinematics(garbage, q, N, pose, 3));
  EXPECT(URVM_STATUS_NULL_POINTER, urvm_primary_jacobian(NULL, q, N, out, 2 * N));
  EXPECT(URVM_STATUS_NULL_POINTER, urvm_primary_jacobian(m, NULL, N, out, 2 * N));
  EXPECT(URVM_STATUS_NULL_POINTER, urvm_primary_jacobian(m, q, N, NULL, 2 * N));
  EXPECT(URVM_STATUS_DIMENSION_MISMATCH, urvm_primary_jacobian(m, q, N, out, 2 * N + 1));
  EXPECT(URVM_STATUS_DIMENSION_MISMATCH, urvm_primary_jacobian(m, q, 3, out, 2 * N));
  EXPECT(URVM_STATUS_NON_FINITE, urvm_primary_jacobian(m, q_nan, N, out, 2 * N));
  EXPECT(URVM_STATUS_NULL_POINTER, urvm_collective_jacobian(NULL, q, N, out, 5 * N));
  EXPECT(URVM_STATUS_NULL_POINTER, urvm_collective_jacobian(m, NULL, N, out, 5 * N));
  EXPECT(URVM_STATUS_NULL_POINTER, urvm_collective_jacobian(m, q, N, NULL, 5 * N));
  EXPECT(URVM_STATUS_DIMENSION_MISMATCH, urvm_collective_jacobian(m, q, N, out, 2 * N));
  EXPECT(URVM_STATUS_NON_FINITE, urvm_collective_jacobian(m, q_inf, N, out, 5 * N));
  EXPECT(URVM_STATUS_NULL_POINTER, urvm_primary_jacobian_derivative(NULL, q, N, 3, out, 2 * N));
  EXPECT(URVM_STATUS_NULL_POINTER, urvm_primary_jacobian_derivative(m, NULL, N, 3, out, 2 * N));
  EXPECT(URVM_STATUS_NULL_POINTER, urvm_primary_jacobian_derivative(m, q, N, 3, NULL, 2 * N));
  EXPECT(URVM_STATUS_INVALID_PARAMETER, urvm_primary_jacobian_derivative(m, q, N, N, out, 2 * N));
  EXPECT(URVM_STATUS_DIMENSION_MISMATCH, urvm_primary_jacobian_derivative(m, q, N, 3, out, N));
  EXPECT(URVM_STATUS_NON_FINITE, urvm_primary_jacobian_derivative(m, q_nan, N, 3, out, 2 * N));
  UrvmMobility mob = {sizeof mob}, mob_bad = {0};
  EXPECT(URVM_STATUS_NULL_POINTER, urvm_mobility_index(NULL, q, N, &mob));
  EXPECT(URVM_STATUS_NULL_POINTER, urvm_mobility_index(m, NULL, N, &mob));
  EXPECT(URVM_STATUS_NULL_POINTER, urvm_mobility_index(m, q, N, NULL));
  EXPECT(URVM_STATUS_VERSION_MISMATCH, urvm_mobility_index(m, q, N, &mob_bad));
  EXPECT(URVM_STATUS_DIMENSION_MISMATCH, urvm_mobility_index(m, q, 0, &mob));
  EXPECT(URVM_STATUS_NON_FINITE, urvm_mobility_index(m, q_nan, N, &mob));
  EXPECT(URVM_STATUS_NULL_POINTER, urvm_mobility_gradient(NULL, q, N, out, N, &mob));
  EXPECT(URVM_STATUS_NULL_POINTER, urvm_mobility_gradient(m, NULL, N, out, N, &mob));
  EXPECT(URVM_STATUS_NULL_POINTER, urvm_mobility_gradient(m, q, N, NULL, N, &mob));
  EXPECT(URVM_STATUS_DIMENSION_MISMATCH, urvm_mobility_gradient(m, q, N, out, N - 1, &mob));
  EXPECT(URVM_STATUS_VERSION_MISMATCH, urvm_mobility_gradient(m, q, N, out, N, &mob_bad));
  EXPECT(URVM_STATUS_NON_FINITE, urvm_mobility_gradient(m, q_inf, N, out, N, NULL));

  /* weighted pseudoinverse */
  double j[6] = {1, 2, 3, 4, 5, 6}, w3[3] = {1, 1, 1}, pv[6];
  OK(urvm_weighted_pinv(j, 2, 3, 6, w3, 3, 1e-14, pv, 6));
  EXPECT(URVM_STATUS_NULL_POINTER, urvm_weighted_pinv(NULL, 2, 3, 6, w3, 3, 1e-14, pv, 6));
  EXPECT(URVM_STATUS_NULL_POINTER, urvm_weighted_pinv(j, 2, 3, 6, NULL, 3, 1e-14, pv, 6));
  EXPECT(URVM_STATUS_NULL_POINTER, urvm_weighted_pinv(j, 2, 3, 6, w3, 3, 1e-14, NULL, 6));
  EXPECT(URVM_STATUS_INVALID_PARAMETER, urvm_weighted_pinv(j, 0, 3, 0, w3, 3, 1e-14, pv, 0));
  EXPECT(URVM_STATUS_INVALID_PARAMETER,
         urvm_weighted_pinv(j, 2, URVM_PINV_MAX_DIM + 1, 6, w3, 3, 1e-14, pv, 6));
  EXPECT(URVM_STATUS_DIMENSION_MISMATCH, urvm_weighted_pinv(j, 2, 3, 5, w3, 3, 1e-14, pv, 6));
  EXPECT(URVM_STATUS_DIMENSION_MISMATCH, urvm_weighted_pinv(j, 2, 3, 6, w3, 2, 1e-14, pv, 6));
  EXPECT(URVM_STATUS_DIMENSION_MISMATCH, urvm_weighted_pinv(j, 2, 3, 6, w3, 3, 1e-14, pv, 4));
  double jn[6] = {1, 2, nan, 4, 5, 6}, wz[3] = {1, 0, 1}, wn[3] = {1, inf, 1};
  EXPECT(URVM_STATUS_NON_FINITE, urvm_weighted_pinv(jn, 2, 3, 6, w3, 3, 1e-14, pv, 6));
  EXPECT(URVM_STATUS_NON_FINITE, urvm_weighted_pinv(j, 2, 3, 6, wn, 3, 1e-14, pv, 6));
  EXPECT(URVM_STATUS_INVALID_PARAMETER, urvm_weighted_pinv(j, 2, 3, 6, wz, 3, 1e-14, pv, 6));
  EXPECT(URVM_STATUS_INVALID_PARAMETER, urvm_weighted_pinv(j, 2, 3, 6, w3, 3, 0.0, pv, 6));
  EXPECT(URVM_STATUS_INVALID_PARAMETER, urvm_weighted_pinv(j, 2, 3, 6, w3, 3, nan, pv, 6));

  /* schemes */
  const char *name = NULL;
  uint32_t scheme = 0;
  EXPECT(URVM_STATUS_INVALID_PARAMETER, urvm_scheme_name(6, &name));
  EXPECT(URVM_STATUS_NULL_POINTER, urvm_scheme_name(0, NULL));
  EXPECT(URVM_STATUS_UNKNOWN_NAME, urvm_scheme_from_name("dexterous-ish", &scheme));
  EXPECT(URVM_STATUS_NULL_POINTER, urvm_scheme_from_name(NULL, &scheme));
  EXPECT(URVM_STATUS_NULL_POINTER, urvm_scheme_from_name("dexterous", NULL));
  for (uint32_t s = 0; s < 6; s++) {
    OK(urvm_scheme_name(s, &name));
    OK(urvm_scheme_from_name(name, &scheme));
    CHECK(scheme == s, "scheme %u round trip", s);
  }
  CHECK(URVM_SCHEME_DEXTEROUS_STRICT == 5 && URVM_SCHEME_MIN_NORM == 0, "scheme values");

  /* resolver parameters and creation */
  UrvmResolverParams rp = {sizeof rp}, rb;
  UrvmResolver *r = NULL, *r2 = NULL;
  EXPECT(URVM_STATUS_NULL_POINTER, urvm_resolver_params_default(NULL, 3));
  EXPECT(URVM_STATUS_INVALID_PARAMETER, urvm_resolver_params_default(&rp, 0));
  EXPECT(URVM_STATUS_INVALID_PARAMETER, urvm_resolver_params_default(&rp, URVM_MAX_LINKS + 1));
  rb.struct_size = 3;
  EXPECT(URVM_STATUS_VERSION_MISMATCH, urvm_resolver_params_default(&rb, 3));
  OK(urvm_resolver_params_default(&rp, 3));
  CHECK(rp.scheme == URVM_SCHEME_DEXTEROUS_STRICT && rp.n_dof == N && rp.lambda == 10.0 &&
            rp.rho_bar == 1.3 && rp.winv[2] == 1e-8 && rp.ks[2] == 100.0,
        "paper defaults");
  EXPECT(URVM_STATUS_NULL_POINTER, urvm_resolver_create(NULL, &rp, &r2));
  EXPECT(URVM_STATUS_NULL_POINTER, urvm_resolver_create(m, NULL, &r2));
  EXPECT(URVM_STATUS_NULL_POINTER, urvm_resolver_create(m, &rp, NULL));
  EXPECT(URVM_STATUS_INVALID_HANDLE, urvm_resolver_create(garbage, &rp, &r2));
  rb = rp;
  rb.struct_size = sizeof rb + 8;
  EXPECT(URVM_STATUS_VERSION_MISMATCH, urvm_resolver_create(m, &rb, &r2));
  rb = rp;
  rb.n_dof = 7;
  EXPECT(URVM_STATUS_DIMENSION_MISMATCH, urvm_resolver_create(m, &rb, &r2));
  rb = rp;
  rb.scheme = 6;
  EXPECT(URVM_STATUS_INVALID_PARAMETER, urvm_resolver_create(m, &rb, &r2));
  rb = rp;
  rb.lambda = nan;
  EXPECT(URVM_STATUS_NON_FINITE, urvm_resolver_create(m, &rb, &r2));
  rb = rp;
  rb.winv[4] = inf;
  EXPECT(URVM_STATUS_NON_FINITE, urvm_resolver_create(m, &rb, &r2));
  rb = rp;
  rb.winv[2] = 0.0;
  EXPECT(URVM_STATUS_INVALID_PARAMETER, urvm_resolver_create(m, &rb, &r2));
  rb = rp;
  rb.rho_bar = -1.0;
  EXPECT(URVM_STATUS_INVALID_PARAMETER, urvm_resolver_create(m, &rb, &r2));
  rb = rp;
  rb.kp[1] = -10.0;
  EXPECT(URVM_STATUS_INVALID_PARAMETER, urvm_resolver_create(m, &rb, &r2));
  rb = rp;
  rb.station_mode = 2;
  EXPECT(URVM_STATUS_INVALID_PARAMETER, urvm_resolver_create(m, &rb, &r2));
  rb = rp;
  rb.station_mode = URVM_STATION_MODE_FIXED;
  rb.station[1] = nan;
  EXPECT(URVM_STATUS_NON_FINITE, urvm_resolver_create(m, &rb, &r2));
  rb = rp;
  rb.damping_eps = 2.0;
  EXPECT(URVM_STATUS_INVALID_PARAMETER, urvm_resolver_create(m, &rb, &r2));
  rb = rp;
  rb.pinv_rtol = 1.0;
  EXPECT(URVM_STATUS_INVALID_PARAMETER, urvm_resolver_create(m, &rb, &r2));
  rb = rp;
  rb.switch_width = 0.0;
  EXPECT(URVM_STATUS_INVALID_PARAMETER, urvm_resolver_create(m, &rb, &r2));
  CHECK(r2 == NULL, "failed create leaves NULL");
  OK(urvm_resolver_create(m, &rp, &r));
  EXPECT(URVM_STATUS_NULL_POINTER, urvm_resolver_n_dof(NULL, &n));
  EXPECT(URVM_STATUS_NULL_POINTER, urvm_resolver_n_dof(r, NULL));
  EXPECT(URVM_STATUS_INVALID_HANDLE, urvm_resolver_n_dof((UrvmResolver *)m, &n));
  EXPECT(URVM_STATUS_INVALID_HANDLE, urvm_model_n_dof((UrvmModel *)r, &n));
  EXPECT(URVM_STATUS_NULL_POINTER, urvm_resolver_reset(NULL));
  EXPECT(URVM_STATUS_INVALID_HANDLE, urvm_resolver_reset((UrvmResolver *)garbage));

  /* the step: every bad argument fails and changes nothing */
  const double pos[2] = {3.0, 1.7320508075688772}, vel[2] = {0.01, 0.02};
  const double pos_nan[2] = {3.0, nan}, vel_inf[2] = {inf, 0.0};
  double qdot[N], qd[N];
  UrvmDiagnostics d = {sizeof d}, d_bad = {0};
  EXPECT(URVM_STATUS_NULL_POINTER, urvm_resolver_step(NULL, q, N, pos, 2, vel, 2, 1e-3, 0, qdot, N, qd, N, &d));
  EXPECT(URVM_STATUS_INVALID_HANDLE,
         urvm_resolver_step((UrvmResolver *)wild, q, N, pos, 2, vel, 2, 1e-3, 0, qdot, N, qd, N, &d));
  EXPECT(URVM_STATUS_NULL_POINTER, urvm_resolver_step(r, NULL, N, pos, 2, vel, 2, 1e-3, 0, qdot, N, qd, N, &d));
  EXPECT(URVM_STATUS_DIMENSION_MISMATCH,
         urvm_resolver_step(r, q, N - 1, pos, 2, vel, 2, 1e-3, 0, qdot, N, qd, N, &d));
  EXPECT(URVM_STATUS_NON_FINITE, urvm_resolver_step(r, q_nan, N, pos, 2, vel, 2, 1e-3, 0, qdot, N, qd, N, &d));
  EXPECT(URVM_STATUS_NULL_POINTER, urvm_resolver_step(r, q, N, NULL, 2, vel, 2, 1e-3, 0, qdot, N, qd, N, &d));
  EXPECT(URVM_STATUS_DIMENSION_MISMATCH,
         urvm_resolver_step(r, q, N, pos, 3, vel, 2, 1e-3, 0, qdot, N, qd, N, &d));
  EXPECT(URVM_STATUS_NON_FINITE, urvm_resolver_step(r, q, N, pos_nan, 2, vel, 2, 1e-3, 0, qdot, N, qd, N, &d));
  EXPECT(URVM_STATUS_NULL_POINTER, urvm_resolver_step(r, q, N, pos, 2, NULL, 2, 1e-3, 0, qdot, N, qd, N, &d));
  EXPECT(URVM_STATUS_DIMENSION_MISMATCH,
         urvm_resolver_step(r, q, N, pos, 2, vel, 1, 1e-3, 0, qdot, N, qd, N, &d));
  EXPECT(URVM_STATUS_NON_FINITE, urvm_resolver_step(r, q, N, pos, 2, vel_inf, 2, 1e-3, 0, qdot, N, qd, N, &d));
  EXPECT(URVM_STATUS_INVALID_PARAMETER, urvm_resolver_step(r, q, N, pos, 2, vel, 2, 0.0, 0, qdot, N, qd, N, &d));
  EXPECT(URVM_STATUS_INVALID_PARAMETER,
         urvm_resolver_step(r, q, N, pos, 2, vel, 2, -1e-3, 0, qdot, N, qd, N, &d));
  EXPECT(URVM_STATUS_NON_FINITE, urvm_resolver_step(r, q, N, pos, 2, vel, 2, nan, 0, qdot, N, qd, N, &d));
  EXPECT(URVM_STATUS_NON_FINITE, urvm_resolver_step(r, q, N, pos, 2, vel, 2, inf, 0, qdot, N, qd, N, &d));
  EXPECT(URVM_STATUS_INVALID_PARAMETER,
         urvm_resolver_step(r, q, N, pos, 2, vel, 2, 1e-3, 0x8, qdot, N, qd, N, &d));
  EXPECT(URVM_STATUS_NULL_POINTER, urvm_resolver_step(r, q, N, pos, 2, vel, 2, 1e-3, 0, NULL, N, qd, N, &d));
  EXPECT(URVM_STATUS_DIMENSION_MISMATCH,
         urvm_resolver_step(r, q, N, pos, 2, vel, 2, 1e-3, 0, qdot, N + 1, qd, N, &d));
  EXPECT(URVM_STATUS_NULL_POINTER, urvm_resolver_step(r, q, N, pos, 2, vel, 2, 1e-3, 0, qdot, N, NULL, N, &d));
  EXPECT(URVM_STATUS_DIMENSION_MISMATCH,
         urvm_resolver_step(r, q, N, pos, 2, vel, 2, 1e-3, 0, qdot, N, qd, 2, &d));
  EXPECT(URVM_STATUS_VERSION_MISMATCH,
         urvm_resolver_step(r, q, N, pos, 2, vel, 2, 1e-3, 0, qdot, N, qd, N, &d_bad));
  /* After all those failures the first real step equals that of a fresh resolver. */
  double qdot_a[N], qd_a[N], qdot_b[N], qd_b[N];
  UrvmDiagnostics da = {sizeof da}, db = {sizeof db};
  OK(urvm_resolver_step(r, q, N, pos, 2, vel, 2, 1e-3, 0, qdot_a, N, qd_a, N, &da));
  OK(urvm_resolver_create(m, &rp, &r2));
  OK(urvm_resolver_step(r2, q, N, pos, 2, vel, 2, 1e-3, 0, qdot_b, N, qd_b, N, &db));
  CHECK(memcmp(qdot_a, qdot_b, sizeof qdot_a) == 0 && memcmp(qd_a, qd_b, sizeof qd_a) == 0 &&
            da.rho == db.rho,
        "failed steps left a trace in the resolver");
  CHECK(da.struct_size == sizeof da, "diagnostics struct_size kept");
  OK(urvm_resolver_step(r2, q, N, pos, 2, vel, 2, 1e-3, 0, qdot_b, N, qd_b, N, NULL)); /* diag optional */
  OK(urvm_resolver_free(r2));

  /* begin_step / rates */
  UrvmResolver *r3 = NULL;
  OK(urvm_resolver_create(m, &rp, &r3));
  EXPECT(URVM_STATUS_INVALID_PARAMETER, urvm_resolver_rates(r3, q, N, pos, 2, vel, 2, qdot, N, &d));
  EXPECT(URVM_STATUS_NULL_POINTER, urvm_resolver_begin_step(NULL, q, N, 1e-3));
  EXPECT(URVM_STATUS_NULL_POINTER, urvm_resolver_begin_step(r3, NULL, N, 1e-3));
  EXPECT(URVM_STATUS_DIMENSION_MISMATCH, urvm_resolver_begin_step(r3, q, N + 2, 1e-3));
  EXPECT(URVM_STATUS_NON_FINITE, urvm_resolver_begin_step(r3, q_nan, N, 1e-3));
  EXPECT(URVM_STATUS_INVALID_PARAMETER, urvm_resolver_begin_step(r3, q, N, 0.0));
  EXPECT(URVM_STATUS_NON_FINITE, urvm_resolver_begin_step(r3, q, N, nan));
  OK(urvm_resolver_begin_step(r3, q, N, 1e-3));
  EXPECT(URVM_STATUS_NULL_POINTER, urvm_resolver_rates(NULL, q, N, pos, 2, vel, 2, qdot, N, &d));
  EXPECT(URVM_STATUS_NULL_POINTER, urvm_resolver_rates(r3, NULL, N, pos, 2, vel, 2, qdot, N, &d));
  EXPECT(URVM_STATUS_NULL_POINTER, urvm_resolver_rates(r3, q, N, NULL, 2, vel, 2, qdot, N, &d));
  EXPECT(URVM_STATUS_NULL_POINTER, urvm_resolver_rates(r3, q, N, pos, 2, NULL, 2, qdot, N, &d));
  EXPECT(URVM_STATUS_NULL_POINTER, urvm_resolver_rates(r3, q, N, pos, 2, vel, 2, NULL, N, &d));
  EXPECT(URVM_STATUS_DIMENSION_MISMATCH,
         urvm_resolver_rates(r3, q, 1, pos, 2, vel, 2, qdot, N, &d));
  EXPECT(URVM_STATUS_DIMENSION_MISMATCH,
         urvm_resolver_rates(r3, q, N, pos, 1, vel, 2, qdot, N, &d));
  EXPECT(URVM_STATUS_DIMENSION_MISMATCH,
         urvm_resolver_rates(r3, q, N, pos, 2, vel, 3, qdot, N, &d));
  EXPECT(URVM_STATUS_DIMENSION_MISMATCH,
         urvm_resolver_rates(r3, q, N, pos, 2, vel, 2, qdot, 0, &d));
  EXPECT(URVM_STATUS_NON_FINITE, urvm_resolver_rates(r3, q_inf, N, pos, 2, vel, 2, qdot, N, &d));
  EXPECT(URVM_STATUS_NON_FINITE, urvm_resolver_rates(r3, q, N, pos_nan, 2, vel, 2, qdot, N, &d));
  EXPECT(URVM_STATUS_VERSION_MISMATCH,
         urvm_resolver_rates(r3, q, N, pos, 2, vel, 2, qdot, N, &d_bad));
  OK(urvm_resolver_rates(r3, q, N, pos, 2, vel, 2, qdot, N, NULL));
  OK(urvm_resolver_reset(r3));
  EXPECT(URVM_STATUS_INVALID_PARAMETER, urvm_resolver_rates(r3, q, N, pos, 2, vel, 2, qdot, N, &d));

  /* freed handles: use after free and double free are detected */
  OK(urvm_resolver_free(r3));
  EXPECT(URVM_STATUS_INVALID_HANDLE, urvm_resolver_reset(r3));
  EXPECT(URVM_STATUS_INVALID_HANDLE, urvm_resolver_step(r3, q, N, pos, 2, vel, 2, 1e-3, 0, qdot, N, qd, N, &d));
  EXPECT(URVM_STATUS_INVALID_HANDLE, urvm_resolver_free(r3));
  EXPECT(URVM_STATUS_INVALID_HANDLE, urvm_resolver_free((UrvmResolver *)garbage));
  EXPECT(URVM_STATUS_INVALID_HANDLE, urvm_resolver_free((UrvmResolver *)m)); /* wrong kind */
  OK(urvm_resolver_free(NULL));

  /* trajectories */
  UrvmTrajectory *tr = NULL, *tr2 = NULL;
  double wp[4] = {0, 0, 1, 2}, wp_nan[4] = {0, nan, 1, 2}, dur[1] = {2.0}, dur0[1] = {0.0};
  double p2[2], v2[2], a2[2], tdur = 0;
  EXPECT(URVM_STATUS_NULL_POINTER, urvm_trajectory_create(NULL, 4, dur, 1, &tr2));
  EXPECT(URVM_STATUS_NULL_POINTER, urvm_trajectory_create(wp, 4, NULL, 1, &tr2));
  EXPECT(URVM_STATUS_NULL_POINTER, urvm_trajectory_create(wp, 4, dur, 1, NULL));
  EXPECT(URVM_STATUS_DIMENSION_MISMATCH, urvm_trajectory_create(wp, 3, dur, 1, &tr2));
  EXPECT(URVM_STATUS_DIMENSION_MISMATCH, urvm_trajectory_create(wp, 4, dur, 0, &tr2));
  EXPECT(URVM_STATUS_NON_FINITE, urvm_trajectory_create(wp_nan, 4, dur, 1, &tr2));
  EXPECT(URVM_STATUS_INVALID_PARAMETER, urvm_trajectory_create(wp, 4, dur0, 1, &tr2));
  OK(urvm_trajectory_create(wp, 2, NULL, 0, &tr2)); /* a single point, held */
  OK(urvm_trajectory_sample(tr2, 5.0, p2, 2, v2, 2, a2, 2));
  CHECK(p2[0] == 0 && p2[1] == 0 && v2[0] == 0, "held point");
  OK(urvm_trajectory_free(tr2));
  OK(urvm_trajectory_create(wp, 4, dur, 1, &tr));
  OK(urvm_trajectory_sample(tr, 2.0, p2, 2, v2, 2, a2, 2));
  CHECK(p2[0] == 1 && p2[1] == 2 && v2[0] == 0 && v2[1] == 0, "waypoint reached at rest");
  EXPECT(URVM_STATUS_NULL_POINTER, urvm_trajectory_create_paper(NULL, 10.0, &tr2));
  EXPECT(URVM_STATUS_NULL_POINTER, urvm_trajectory_create_paper(m, 10.0, NULL));
  EXPECT(URVM_STATUS_NON_FINITE, urvm_trajectory_create_paper(m, nan, &tr2));
  EXPECT(URVM_STATUS_INVALID_PARAMETER, urvm_trajectory_create_paper(m, -1.0, &tr2));
  EXPECT(URVM_STATUS_INVALID_HANDLE, urvm_trajectory_create_paper(garbage, 10.0, &tr2));
  EXPECT(URVM_STATUS_NULL_POINTER, urvm_trajectory_sample(NULL, 0.0, p2, 2, v2, 2, a2, 2));
  EXPECT(URVM_STATUS_NULL_POINTER, urvm_trajectory_sample(tr, 0.0, NULL, 2, v2, 2, a2, 2));
  EXPECT(URVM_STATUS_NULL_POINTER, urvm_trajectory_sample(tr, 0.0, p2, 2, NULL, 2, a2, 2));
  EXPECT(URVM_STATUS_NULL_POINTER, urvm_trajectory_sample(tr, 0.0, p2, 2, v2, 2, NULL, 2));
  EXPECT(URVM_STATUS_DIMENSION_MISMATCH, urvm_trajectory_sample(tr, 0.0, p2, 3, v2, 2, a2, 2));
  EXPECT(URVM_STATUS_DIMENSION_MISMATCH, urvm_trajectory_sample(tr, 0.0, p2, 2, v2, 1, a2, 2));
  EXPECT(URVM_STATUS_DIMENSION_MISMATCH, urvm_trajectory_sample(tr, 0.0, p2, 2, v2, 2, a2, 0));
  EXPECT(URVM_STATUS_NON_FINITE, urvm_trajectory_sample(tr, nan, p2, 2, v2, 2, a2, 2));
  EXPECT(URVM_STATUS_INVALID_HANDLE,
         urvm_trajectory_sample((UrvmTrajectory *)m, 0.0, p2, 2, v2, 2, a2, 2));
  EXPECT(URVM_STATUS_NULL_POINTER, urvm_trajectory_duration(NULL, &tdur));
  EXPECT(URVM_STATUS_NULL_POINTER, urvm_trajectory_duration(tr, NULL));
  OK(urvm_trajectory_duration(tr, &tdur));
  CHECK(tdur == 2.0, "duration %g", tdur);

  /* simulations */
  UrvmSimulationParams sp = {sizeof sp}, sb;
  UrvmSimulation *sim = NULL, *sim2 = NULL;
  UrvmSummary sum = {sizeof sum}, sum_bad = {0};
  EXPECT(URVM_STATUS_NULL_POINTER, urvm_simulation_params_default(NULL, 3));
  EXPECT(URVM_STATUS_INVALID_PARAMETER, urvm_simulation_params_default(&sp, 0));
  sb.struct_size = 1;
  EXPECT(URVM_STATUS_VERSION_MISMATCH, urvm_simulation_params_default(&sb, 3));
  OK(urvm_simulation_params_default(&sp, 3));
  CHECK(sp.dt == 1e-3 && sp.integrator == URVM_INTEGRATOR_RK4 && sp.n_dof == N, "sim defaults");
  sp.record_horizon = 0.1;
  EXPECT(URVM_STATUS_NULL_POINTER, urvm_simulation_create(NULL, &rp, tr, &sp, &sim2));
  EXPECT(URVM_STATUS_NULL_POINTER, urvm_simulation_create(m, NULL, tr, &sp, &sim2));
  EXPECT(URVM_STATUS_NULL_POINTER, urvm_simulation_create(m, &rp, NULL, &sp, &sim2));
  EXPECT(URVM_STATUS_NULL_POINTER, urvm_simulation_create(m, &rp, tr, NULL, &sim2));
  EXPECT(URVM_STATUS_NULL_POINTER, urvm_simulation_create(m, &rp, tr, &sp, NULL));
  EXPECT(URVM_STATUS_INVALID_HANDLE,
         urvm_simulation_create(m, &rp, (UrvmTrajectory *)garbage, &sp, &sim2));
  sb = sp;
  sb.integrator = 2;
  EXPECT(URVM_STATUS_INVALID_PARAMETER, urvm_simulation_create(m, &rp, tr, &sb, &sim2));
  sb = sp;
  sb.dt = 0.0;
  EXPECT(URVM_STATUS_INVALID_PARAMETER, urvm_simulation_create(m, &rp, tr, &sb, &sim2));
  sb = sp;
  sb.dt = nan;
  EXPECT(URVM_STATUS_NON_FINITE, urvm_simulation_create(m, &rp, tr, &sb, &sim2));
  sb = sp;
  sb.n_dof = 5;
  EXPECT(URVM_STATUS_DIMENSION_MISMATCH, urvm_simulation_create(m, &rp, tr, &sb, &sim2));
  sb = sp;
  sb.q0[3] = inf;
  EXPECT(URVM_STATUS_NON_FINITE, urvm_simulation_create(m, &rp, tr, &sb, &sim2));
  sb = sp;
  sb.record_horizon = -1.0;
  EXPECT(URVM_STATUS_INVALID_PARAMETER, urvm_simulation_create(m, &rp, tr, &sb, &sim2));
  sb = sp;
  sb.struct_size = 0;
  EXPECT(URVM_STATUS_VERSION_MISMATCH, urvm_simulation_create(m, &rp, tr, &sb, &sim2));
  rb = rp;
  rb.lambda = -1.0;
  EXPECT(URVM_STATUS_INVALID_PARAMETER, urvm_simulation_create(m, &rb, tr, &sp, &sim2));
  OK(urvm_simulation_create(m, &rp, tr, &sp, &sim));
  EXPECT(URVM_STATUS_NULL_POINTER, urvm_simulation_step(NULL, &d));
  EXPECT(URVM_STATUS_VERSION_MISMATCH, urvm_simulation_step(sim, &d_bad));
  OK(urvm_simulation_step(sim, NULL));
  OK(urvm_simulation_run(sim, 0.5)); /* past the record horizon: grows */
  EXPECT(URVM_STATUS_NULL_POINTER, urvm_simulation_run(NULL, 1.0));
  EXPECT(URVM_STATUS_NON_FINITE, urvm_simulation_run(sim, nan));
  EXPECT(URVM_STATUS_INVALID_PARAMETER, urvm_simulation_run(sim, 0.1)); /* before now */
  EXPECT(URVM_STATUS_INVALID_PARAMETER, urvm_simulation_run(sim, 1e300)); /* too many steps */
  double t = 0;
  EXPECT(URVM_STATUS_NULL_POINTER, urvm_simulation_get_state(NULL, &t, q, N, qdot, N));
  EXPECT(URVM_STATUS_NULL_POINTER, urvm_simulation_get_state(sim, &t, NULL, N, qdot, N));
  EXPECT(URVM_STATUS_NULL_POINTER, urvm_simulation_get_state(sim, &t, q, N, NULL, N));
  EXPECT(URVM_STATUS_DIMENSION_MISMATCH, urvm_simulation_get_state(sim, &t, q, 4, qdot, N));
  EXPECT(URVM_STATUS_DIMENSION_MISMATCH, urvm_simulation_get_state(sim, &t, q, N, qdot, 7));
  OK(urvm_simulation_get_state(sim, NULL, q, N, qdot, N)); /* time optional */
  OK(urvm_simulation_get_state(sim, &t, q, N, qdot, N));
  CHECK(fabs(t - 0.5) < 1e-12, "time after run(0.5): %.17g", t);
  EXPECT(URVM_STATUS_NULL_POINTER, urvm_simulation_summary(NULL, &sum));
  EXPECT(URVM_STATUS_NULL_POINTER, urvm_simulation_summary(sim, NULL));
  EXPECT(URVM_STATUS_VERSION_MISMATCH, urvm_simulation_summary(sim, &sum_bad));
  OK(urvm_simulation_summary(sim, &sum));
  CHECK(fabs(sum.duration - 0.5) < 1e-12, "summary duration %.17g", sum.duration);
  EXPECT(URVM_STATUS_NULL_POINTER, urvm_simulation_reset(NULL));
  OK(urvm_simulation_reset(sim));
  OK(urvm_simulation_free(sim));
  EXPECT(URVM_STATUS_INVALID_HANDLE, urvm_simulation_step(sim, NULL));
  EXPECT(URVM_STATUS_INVALID_HANDLE, urvm_simulation_free(sim));
  OK(urvm_simulation_free(NULL));

  OK(urvm_trajectory_free(tr));
  EXPECT(URVM_STATUS_INVALID_HANDLE, urvm_trajectory_free(tr));
  EXPECT(URVM_STATUS_INVALID_HANDLE, urvm_trajectory_duration(tr, &tdur));
  OK(urvm_trajectory_free(NULL));
  OK(urvm_resolver_free(r));
  OK(urvm_model_free(m));
  EXPECT(URVM_STATUS_INVALID_HANDLE, urvm_model_free(m));
  EXPECT(URVM_STATUS_INVALID_HANDLE, urvm_forward_kinematics(m, q, N, pose, 3));
  EXPECT(URVM_STATUS_INVALID_HANDLE, urvm_model_free(garbage));
  OK(urvm_model_free(NULL));
}

/* ------------------------------------------------------------------------ */

static void test_handle_churn(const UrvmModel *model) {
  size_t before = 0, after = 0, peak = 0;
  OK(urvm_live_handle_count(&before));
  UrvmModelParams mp = {sizeof mp};
  UrvmResolverParams rp = {sizeof rp};
  UrvmSimulationParams sp = {sizeof sp};
  OK(urvm_model_params_default(&mp));
  OK(urvm_resolver_params_default(&rp, 3));
  OK(urvm_simulation_params_default(&sp, 3));
  sp.record_horizon = 0.0;
  UrvmDynamicsParams dp = {sizeof dp};
  UrvmControllerParams cp = {sizeof cp};
  OK(urvm_dynamics_params_default(&dp, model));
  OK(urvm_controller_params_default(&cp, 3));
  int failures = 0;
  UrvmClosedLoopParams lp = {sizeof lp};
  OK(urvm_closed_loop_params_default(&lp, 3));
  enum { ROUNDS = 1250, KINDS = 8 }; /* 8 handles a round: 10,000 handles */
  for (int i = 0; i < ROUNDS; i++) {
    UrvmModel *m = NULL;
    UrvmResolver *r = NULL;
    UrvmTrajectory *t = NULL;
    UrvmSimulation *s = NULL;
    UrvmDynamics *dy = NULL;
    UrvmController *c = NULL;
    UrvmClosedLoop *cl = NULL;
    UrvmControlLoop *lo = NULL;
    rp.scheme = (uint32_t)(i % 6);
    failures += urvm_model_create(&mp, &m) != URVM_STATUS_OK;
    failures += urvm_resolver_create(m, &rp, &r) != URVM_STATUS_OK;
    failures += urvm_trajectory_create_paper(model, 10.0, &t) != URVM_STATUS_OK;
    failures += urvm_simulation_create(m, &rp, t, &sp, &s) != URVM_STATUS_OK;
    failures += urvm_dynamics_create(m, &dp, &dy) != URVM_STATUS_OK;
    failures += urvm_controller_create(m, &dp, &cp, &c) != URVM_STATUS_OK;
    failures += urvm_closed_loop_create(m, &rp, t, &dp, &cp, &lp, &cl) != URVM_STATUS_OK;
    failures += urvm_control_loop_create(m, &rp, &dp, &cp, &lo) != URVM_STATUS_OK;
    if (i == ROUNDS / 2) OK(urvm_live_handle_count(&peak));
    failures += urvm_control_loop_free(lo) != URVM_STATUS_OK;
    failures += urvm_closed_loop_free(cl) != URVM_STATUS_OK;
    failures += urvm_controller_free(c) != URVM_STATUS_OK;
    failures += urvm_dynamics_free(dy) != URVM_STATUS_OK;
    failures += urvm_simulation_free(s) != URVM_STATUS_OK;
    failures += urvm_trajectory_free(t) != URVM_STATUS_OK;
    failures += urvm_resolver_free(r) != URVM_STATUS_OK;
    failures += urvm_model_free(m) != URVM_STATUS_OK;
    /* the freed ones are refused */
    failures += urvm_model_free(m) != URVM_STATUS_INVALID_HANDLE;
  }
  OK(urvm_live_handle_count(&after));
  CHECK(failures == 0, "%d failures while creating and freeing handles", failures);
  CHECK(after == before && peak == before + KINDS, "live handles: %zu before, %zu peak, %zu after",
        before, peak, after);
  printf("handle churn: %d handles created and freed, live count %zu -> %zu\n", KINDS * ROUNDS,
         before, after);
}

/* ------------------------------------------------------------------------ */

static void *thread_main(void *arg) {
  Run *run = (Run *)arg;
  run_rk4(run);
  /* A failure on this thread sets this thread's message only. */
  (void)urvm_model_n_dof(NULL, NULL);
  return NULL;
}

static void test_threads(const UrvmModel *model, const Run single[3]) {
  Run runs[2];
  memset(runs, 0, sizeof runs);
  runs[0].model = model;
  runs[0].scheme = URVM_SCHEME_ROBUST_TASK_PRIORITY;
  runs[1].model = model; /* the model handle is shared: read-only */
  runs[1].scheme = URVM_SCHEME_DEXTEROUS;
  (void)urvm_scheme_name(99, NULL); /* set this thread's message */
  char mine[512];
  snprintf(mine, sizeof mine, "%s", urvm_last_error_message());
  pthread_t th[2];
  for (int i = 0; i < 2; i++)
    CHECK(pthread_create(&th[i], NULL, thread_main, &runs[i]) == 0, "pthread_create");
  for (int i = 0; i < 2; i++) pthread_join(th[i], NULL);
  for (int i = 0; i < 2; i++) {
    CHECK(runs[i].ok, "thread %d failed", i);
    compare_summaries("threaded vs single-threaded", &runs[i].fig.s, &single[i].fig.s);
    CHECK(memcmp(runs[i].q_final, single[i].q_final, sizeof runs[i].q_final) == 0,
          "thread %d: final state differs from the single-threaded run", i);
  }
  CHECK(strcmp(mine, urvm_last_error_message()) == 0,
        "another thread's failure changed this thread's message");
  printf("threads: two resolvers in two threads equal the single-threaded runs\n");
}

int main(int argc, char **argv) {
  for (int i = 1; i < argc; i++) {
    if (strcmp(argv[i], "--cli") == 0 && i + 1 < argc) {
      g_cli = argv[++i];
    } else if (strcmp(argv[i], "--dt") == 0 && i + 1 < argc) {
      g_dt = strtod(argv[++i], NULL);
    } else {
      fprintf(stderr, "usage: %s --cli PATH/TO/urvm [--dt DT]\n", argv[0]);
      return 2;
    }
  }
  if (!g_cli || !(g_dt > 0)) {
    fprintf(stderr, "usage: %s --cli PATH/TO/urvm [--dt DT]\n", argv[0]);
    return 2;
  }
  printf("liburvm %s (header %s), case study at dt = %g s\n", urvm_version(),
         URVM_VERSION_STRING, g_dt);

  UrvmModelParams mp = {sizeof mp};
  UrvmModel *model = NULL;
  OK(urvm_model_params_default(&mp));
  OK(urvm_model_create(&mp, &model));
  if (!model) return 1;

  Run single[3];
  memset(single, 0, sizeof single);
  test_case_study(model, single);
  test_finite_differences(model);
  test_errors();
  test_dynamics(model);
  test_closed_loop(model);
  test_control_loop(model);
  test_handle_churn(model);
  test_threads(model, single);

  OK(urvm_model_free(model));
  size_t live = 1;
  OK(urvm_live_handle_count(&live));
  CHECK(live == 0, "%zu handles still live at exit", live);

  printf("summaries compared (C loops, simulation and closed-loop handles vs the Rust CLI, threads, "
         "resets): "
         "%d figures, %d bit-identical, max |difference| %.3g\n",
         g_compared, g_bit_equal, g_max_diff);
  printf("%d passed, %d failed\n", g_checks - g_failures, g_failures);
  return g_failures == 0 ? 0 : 1;
}
