/* A third-party driver in C: a 1-DOF mass-spring-damper plant
 *   m x'' = u - k x - b x'      (x in m, u the commanded force in N, saturated at force_limit_N)
 * integrated with RK4 in substeps of at most 0.1 ms up to each read's time, the command held
 * between writes (zero-order hold), with its own command watchdog: no write for
 * command_timeout_ns and u is taken as 0, as an amplifier whose watchdog expired.
 * `fail_open: true` makes open() fail the way a missing USB device would.
 *
 * Keys:  mass_kg (required)   spring: {stiffness_N_m (required), damping_N_s_m (0)}
 *        force_limit_N (5)    initial_m (0)    fail_open (false)    serial ("SIM-0001")
 *        command_unit: force_N | torque_Nm (force_N; torque_Nm: a rotary joint, x in rad)
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "csc_teleop/device_plugin.h"

#ifndef SPRING_REPORTED_ABI
#define SPRING_REPORTED_ABI CSC_DEVICE_ABI_VERSION
#endif
/* SPRING_AS_ABI1: the table a driver built against version 1 of the header exports (no
 * servo clock member, the shorter struct_size): the host must still load it. */
#ifdef SPRING_AS_ABI1
#define SPRING_TABLE_ABI 1u
#define SPRING_TABLE_SIZE CSC_DEVICE_PLUGIN_V1_SIZE
#else
#define SPRING_TABLE_ABI CSC_DEVICE_ABI_VERSION
#define SPRING_TABLE_SIZE sizeof(csc_device_plugin)
#endif

struct csc_device {
  double m, k, b, limit, x0;
  int fail_open;
  char serial[64];
  int64_t timeout_ns;
  /* state */
  double x, v, u;
  int64_t t_ns, last_write_ns;
};

static void deriv(const struct csc_device* d, double x, double v, double u, double* dx, double* dv) {
  *dx = v;
  *dv = (u - d->k * x - d->b * v) / d->m;
}

static void rk4(struct csc_device* d, double u, double h) {
  double k1x, k1v, k2x, k2v, k3x, k3v, k4x, k4v;
  deriv(d, d->x, d->v, u, &k1x, &k1v);
  deriv(d, d->x + 0.5 * h * k1x, d->v + 0.5 * h * k1v, u, &k2x, &k2v);
  deriv(d, d->x + 0.5 * h * k2x, d->v + 0.5 * h * k2v, u, &k3x, &k3v);
  deriv(d, d->x + h * k3x, d->v + h * k3v, u, &k4x, &k4v);
  d->x += h / 6.0 * (k1x + 2 * k2x + 2 * k3x + k4x);
  d->v += h / 6.0 * (k1v + 2 * k2v + 2 * k3v + k4v);
}

static csc_device* spring_create(const csc_host_api* host, const csc_config* cfg, csc_device_info* info, char* error,
                                 size_t capacity) {
  const csc_number_spec mass = {"kg", 0, INFINITY, 1, "moving mass"};
  const csc_number_spec stiff = {"N/m", 0, INFINITY, 0, "spring stiffness"};
  const csc_number_spec damp = {"N·s/m", 0, INFINITY, 0, "viscous damping"};
  const csc_number_spec limit = {"N", 0, 1000, 1, "saturation of the commanded force"};
  const csc_number_spec x0 = {"m", -INFINITY, INFINITY, 0, "position at start"};
  const double zero = 0.0, five = 5.0;
  const int32_t no = 0;
  const csc_config* spring = NULL;
  const char* const units[] = {"force_N", "torque_Nm"};
  size_t unit = 0;
  struct csc_device* d = (struct csc_device*)calloc(1, sizeof *d);
  if (d == NULL) {
    snprintf(error, capacity, "out of memory");
    return NULL;
  }
  /* A host of this version or later: members are only ever appended. */
  if (host->abi_version < SPRING_TABLE_ABI || host->struct_size < sizeof(csc_host_api)) {
    snprintf(error, capacity, "host speaks device ABI %u", (unsigned)host->abi_version);
    free(d);
    return NULL;
  }
  if (host->number(cfg, "mass_kg", NULL, &mass, &d->m) != 0 ||
      host->section(cfg, "spring", 1, "the spring and damper", &spring) != 0 ||
      host->number(spring, "stiffness_N_m", NULL, &stiff, &d->k) != 0 ||
      host->number(spring, "damping_N_s_m", &zero, &damp, &d->b) != 0 ||
      host->number(cfg, "force_limit_N", &five, &limit, &d->limit) != 0 ||
      host->number(cfg, "initial_m", &zero, &x0, &d->x0) != 0 ||
      host->boolean(cfg, "fail_open", &no, "open() fails (a device that is not plugged in)", &d->fail_open) != 0 ||
      host->text(cfg, "serial", "SIM-0001", "device serial number", d->serial, sizeof d->serial) != 0 ||
      host->choice(cfg, "command_unit", "force_N", units, 2, "force_N: linear (m, N); torque_Nm: rotary (rad, N·m)",
                   &unit) != 0) {
    free(d);
    return NULL; /* the host holds the error, with the line */
  }
  if (d->k == 0 && d->b == 0) {
    host->fail(spring, "stiffness_N_m", "a free mass (no spring, no damper) drifts; give a spring or a damper");
    free(d);
    return NULL;
  }
  info->dof = 1;
  info->command_unit = unit == 0 ? CSC_COMMAND_FORCE_N : CSC_COMMAND_TORQUE_NM;
  info->position_unit = unit == 0 ? CSC_POSITION_M : CSC_POSITION_RAD;
  info->has_force_sensor = 0;
  info->has_button = 0;
  info->has_clutch = 0;
  info->command_limit[0] = d->limit;
  info->command_timeout_ns = 50000000; /* its amplifier's watchdog: 50 ms */
  d->timeout_ns = info->command_timeout_ns;
  return d;
}

static int spring_open(csc_device* d, char* error, size_t capacity) {
  if (d->fail_open) {
    snprintf(error, capacity, "no spring plant with serial %s on the bus", d->serial);
    return -1;
  }
  return 0;
}

static int spring_start(csc_device* d, int64_t t0_ns, char* error, size_t capacity) {
  (void)error;
  (void)capacity;
  d->x = d->x0;
  d->v = 0;
  d->u = 0;
  d->t_ns = t0_ns;
  d->last_write_ns = t0_ns;
  return 0;
}

static int spring_read(csc_device* d, int64_t now_ns, csc_device_state* out) {
  while (d->t_ns < now_ns) {
    int64_t h_ns = now_ns - d->t_ns;
    if (h_ns > 100000) h_ns = 100000;
    const int expired = d->timeout_ns > 0 && d->t_ns - d->last_write_ns >= d->timeout_ns;
    rk4(d, expired ? 0.0 : d->u, (double)h_ns * 1e-9);
    d->t_ns += h_ns;
  }
  out->t_ns = d->t_ns;
  out->position[0] = d->x;
  out->velocity[0] = d->v;
  out->ok = isfinite(d->x) && isfinite(d->v);
  return out->ok ? 0 : -1;
}

static void spring_write(csc_device* d, int64_t now_ns, const double* command, int32_t n) {
  double u = n > 0 ? command[0] : 0.0;
  if (!isfinite(u)) u = 0.0;
  if (u > d->limit) u = d->limit;
  if (u < -d->limit) u = -d->limit;
  d->u = u;
  d->last_write_ns = now_ns;
}

static void spring_zero(csc_device* d) { d->u = 0.0; }

static int spring_set_timeout(csc_device* d, int64_t timeout_ns) {
  d->timeout_ns = timeout_ns;
  return 0;
}

static void spring_close(csc_device* d) { d->u = 0.0; }

static void spring_destroy(csc_device* d) { free(d); }

static const csc_device_plugin kTable = {
    SPRING_TABLE_ABI, SPRING_TABLE_SIZE, "spring_plant",
    "third-party example: mass-spring-damper plant in C", spring_create, spring_open, spring_start, spring_read,
    spring_write, spring_zero, spring_set_timeout, spring_close, spring_destroy,
    NULL /* wait_servo_tick: no servo loop of its own (the node's timer paces it) */};

CSC_DEVICE_PLUGIN_EXPORT uint32_t csc_device_plugin_abi_version(void) { return SPRING_REPORTED_ABI; }
CSC_DEVICE_PLUGIN_EXPORT const csc_device_plugin* csc_device_plugin_get(void) { return &kTable; }
