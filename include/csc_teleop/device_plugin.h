/* csc-teleop — the C ABI of device driver plugins.
 *
 * A driver for a haptic device or a plant is a shared library exporting two functions:
 *
 *   uint32_t csc_device_plugin_abi_version(void);          returns CSC_DEVICE_ABI_VERSION
 *   const csc_device_plugin* csc_device_plugin_get(void);  the driver's function table
 *
 * and is loaded at run time by name from the trial file, so a user adds a driver without
 * rebuilding the runtime:
 *
 *   device:
 *     type: plugin
 *     plugin: my_arm          # libcsc_device_my_arm.so in the search path, or a path to a .so
 *     gain: 2.5               # the driver's own keys, read through csc_host_api
 *
 * The search path: the directories of $CSC_DEVICE_PLUGIN_PATH (colon-separated), then
 * <executable>/../lib/csc_teleop/devices, then the dynamic linker's own search.
 *
 * Life cycle, called by one thread:
 *   create → [open] → (start → read/write… → zero_output)… → [close] → destroy
 *   - create   parses the driver's keys (through the host API) and fills the static
 *              description (csc_device_info). No hardware access: every process that loads
 *              the trial creates its devices to validate the file, only the node opens them.
 *   - open     connects to the hardware before the node reports Ready (not real-time).
 *   - start    prepares a run beginning at clock time t0_ns (not real-time).
 *   - read, write, zero_output   the 1 kHz loop: no blocking, no allocation, no locks, no
 *              logging. The host never passes non-finite commands and clamps them at
 *              command_limit, but a driver saturates again (its amplifier's rule).
 *   - close    zero output and release the hardware (the host zeroes first too).
 *   - wait_servo_tick (version 2, optional) blocks the node's loop thread until the next tick
 *              of the device's own servo loop (an OpenHaptics scheduler callback, a HIL task's
 *              sample clock), for nodes configured with `loop_clock: device`: the vendor's
 *              clock then paces the node instead of the node's timer.
 * Errors: functions returning int return 0 on success; on failure they write a
 * NUL-terminated message into the buffer they are given (at most `capacity` bytes).
 *
 * Plain C, fixed-width types, no C++ across the boundary: a driver may be built with another
 * compiler or in C. The host checks csc_device_plugin_abi_version() before anything else and
 * `struct_size` of the table, so a table from an older ABI is refused instead of misread.
 *
 * Versions: 1 — the table up to `destroy`; 2 — adds csc_device_info.servo_period_ns and
 * csc_device_plugin.wait_servo_tick at the ends of their structs. The host loads both (a
 * version-1 driver is read through its own, shorter `struct_size` and has no servo clock).
 */
#ifndef CSC_TELEOP_DEVICE_PLUGIN_H
#define CSC_TELEOP_DEVICE_PLUGIN_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/** Version of this ABI; any change of a struct or a signature below increments it. */
#define CSC_DEVICE_ABI_VERSION 2u
/** Oldest version this runtime still loads: members are only ever appended to the structs. */
#define CSC_DEVICE_ABI_MIN_VERSION 1u
/** Largest number of joints one device exposes (csc::device::kMaxJoints). */
#define CSC_DEVICE_MAX_JOINTS 8

#if defined(__GNUC__)
#define CSC_DEVICE_PLUGIN_EXPORT __attribute__((visibility("default")))
#else
#define CSC_DEVICE_PLUGIN_EXPORT
#endif

/** Physical meaning of the command a device accepts. */
enum csc_command_unit {
  CSC_COMMAND_FORCE_N = 0,   /**< linear force, N (haptic device tip) */
  CSC_COMMAND_TORQUE_NM = 1, /**< joint torque, N·m (or a virtual plant's normalised input) */
  CSC_COMMAND_VOLTAGE_V = 2  /**< motor voltage, V (Qube-Servo) */
};

/** Unit of positions (and, per second, of velocities). */
enum csc_position_unit {
  CSC_POSITION_RAD = 0, /**< rad, rad/s */
  CSC_POSITION_M = 1    /**< m, m/s */
};

/** Static description of a device, filled by `create`. */
typedef struct csc_device_info {
  int32_t dof;                                  /**< joints used, 1..CSC_DEVICE_MAX_JOINTS */
  int32_t command_unit;                         /**< enum csc_command_unit */
  int32_t position_unit;                        /**< enum csc_position_unit */
  int32_t has_force_sensor;                     /**< 1: csc_device_state.force is measured */
  int32_t has_button;                           /**< 1: csc_device_state.button is meaningful (deadman) */
  int32_t has_clutch;                           /**< 1: csc_device_state.clutch is meaningful */
  double command_limit[CSC_DEVICE_MAX_JOINTS];  /**< |command| <= limit per joint (command unit), > 0 */
  /** The device's own command watchdog: with no write for this long it zeroes its output by
   *  itself (real amplifiers and HIL boards have one). 0: none. set_command_timeout changes it. */
  int64_t command_timeout_ns;
  /** (Version 2) Period of the device's own servo loop, ns, when the driver can pace the node
   *  with it (wait_servo_tick); 0: no servo clock. A driver sets it to the node's period
   *  (csc_host_api.period_ns) when it can run its servo loop at that rate. */
  int64_t servo_period_ns;
} csc_device_info;

/** What the device measured at one instant. */
typedef struct csc_device_state {
  int64_t t_ns;                            /**< clock time the state refers to */
  double position[CSC_DEVICE_MAX_JOINTS];  /**< rad or m */
  double velocity[CSC_DEVICE_MAX_JOINTS];  /**< rad/s or m/s */
  double force[CSC_DEVICE_MAX_JOINTS];     /**< force sensor, N or N·m (if present) */
  int32_t button;                          /**< deadman / stylus button held (if present) */
  int32_t clutch;                          /**< clutch button held (if present) */
  int32_t ok;                              /**< 0: the device reports a fault */
} csc_device_state;

/** A map of the trial file (the device's section or a map nested in it). Valid only during
 *  `create`: a driver copies what it needs. */
typedef struct csc_config csc_config;

/** Constraints and documentation of a numeric key (units in the names: "s", "N/m"). */
typedef struct csc_number_spec {
  const char* unit;       /**< e.g. "N/m"; "" dimensionless */
  double min, max;        /**< accepted range (±INFINITY: none) */
  int32_t min_exclusive;  /**< 1: value must be > min */
  const char* doc;        /**< one line for the config reference */
} csc_number_spec;

/** What the host offers a driver while it is created: typed, documented reads of its keys.
 *  Every read records the key in the config reference and marks it used (a key no read asks
 *  for is refused as unknown after `create`). A read that fails (missing, wrong type, out of
 *  range) returns -1 and the host has recorded the error with file, line and key: the driver
 *  then returns NULL from create. Keys are relative to `cfg`; a NULL `fallback` makes the key
 *  required. */
typedef struct csc_host_api {
  uint32_t abi_version;  /**< CSC_DEVICE_ABI_VERSION of the host */
  uint32_t struct_size;  /**< sizeof(csc_host_api) of the host */
  const char* role;      /**< node role the device serves, e.g. "master", "operator" */
  int64_t period_ns;     /**< the node's loop period */

  /** 1 if `key` is present (and not null) in `cfg`, else 0. */
  int (*has)(const csc_config* cfg, const char* key);
  int (*number)(const csc_config* cfg, const char* key, const double* fallback, const csc_number_spec* spec,
                double* out);
  /** A whole number within spec->min..max. */
  int (*integer)(const csc_config* cfg, const char* key, const int64_t* fallback, const csc_number_spec* spec,
                 int64_t* out);
  int (*boolean)(const csc_config* cfg, const char* key, const int32_t* fallback, const char* doc, int32_t* out);
  /** A string, copied NUL-terminated into out[capacity] (too long: an error). */
  int (*text)(const csc_config* cfg, const char* key, const char* fallback, const char* doc, char* out,
              size_t capacity);
  /** One of `choices[0..n)`; its index in *out_index. A fallback must be one of the choices. */
  int (*choice)(const csc_config* cfg, const char* key, const char* fallback, const char* const* choices, size_t n,
                const char* doc, size_t* out_index);
  /** A list of min_count..max_count numbers into out[max_count]; *count how many. */
  int (*numbers)(const csc_config* cfg, const char* key, const csc_number_spec* spec, size_t min_count,
                 size_t max_count, double* out, size_t* count);
  /** A list of rows of `columns` finite numbers (`[[a, b], ...]`), row-major into
   *  out[max_rows * columns]; absent and not `required`: *rows = 0. `row_form` documents a
   *  row, e.g. "[t_s, x_m]", `constraint` the rules the driver checks itself (fail_row).
   *  More than max_rows rows: an error. */
  int (*rows)(const csc_config* cfg, const char* key, size_t columns, const char* row_form, const char* unit,
              const char* constraint, const char* doc, int32_t required, double* out, size_t max_rows, size_t* rows);
  /** A nested map; absent and not `required`: *out = NULL and 0 is returned. */
  int (*section)(const csc_config* cfg, const char* key, int32_t required, const char* doc, const csc_config** out);
  /** Records a driver's own check that failed at `key` (its line in the file); returns -1. */
  int (*fail)(const csc_config* cfg, const char* key, const char* problem);
  /** The same at row `row` of the list `key`; returns -1. */
  int (*fail_row)(const csc_config* cfg, const char* key, size_t row, const char* problem);
  /** A message in the node's log (0 debug, 1 info, 2 warning, 3 error). Not in the loop. */
  void (*log)(int32_t level, const char* message);
} csc_host_api;

/** An open device: the driver's own object, opaque to the host. */
typedef struct csc_device csc_device;

/** One tick of a device's servo loop (version 2). */
typedef struct csc_servo_tick {
  uint64_t index; /**< ticks since start: a jump of more than 1 means ticks the node missed */
  int64_t t_ns;   /**< clock time (CLOCK_MONOTONIC) of the tick */
} csc_servo_tick;

/** Results of wait_servo_tick. */
enum csc_servo_wait {
  CSC_SERVO_TICK = 1,    /**< a tick came: *tick is filled */
  CSC_SERVO_TIMEOUT = 0, /**< none came before the timeout */
  CSC_SERVO_FAULT = -1   /**< the servo loop failed (vendor error, device lost) */
};

/** The function table a driver exports. Optional entries may be NULL. */
typedef struct csc_device_plugin {
  uint32_t abi_version;  /**< CSC_DEVICE_ABI_VERSION the driver was built with */
  uint32_t struct_size;  /**< sizeof(csc_device_plugin) the driver was built with */
  const char* type;      /**< the device type it reports, e.g. "geomagic_touch" */
  const char* summary;   /**< one line for --list-devices */

  /** Reads the driver's keys from `cfg` through `host` and fills `info`. NULL on failure:
   *  a config read failed (the host holds that error) or `error` says why. */
  csc_device* (*create)(const csc_host_api* host, const csc_config* cfg, csc_device_info* info, char* error,
                        size_t capacity);
  /** Optional: connects to the hardware (before the node reports Ready). */
  int (*open)(csc_device* dev, char* error, size_t capacity);
  /** Prepares a run from clock time t0_ns. */
  int (*start)(csc_device* dev, int64_t t0_ns, char* error, size_t capacity);
  /** Real-time: the state at clock time now_ns (a simulation integrates up to it). Returns
   *  nonzero when the device is faulted (the host then treats the state as not ok). */
  int (*read)(csc_device* dev, int64_t now_ns, csc_device_state* out);
  /** Real-time: applies command[0..n) from now_ns on (n = info.dof). */
  void (*write)(csc_device* dev, int64_t now_ns, const double* command, int32_t n);
  /** Real-time: every output to zero (safe state); idempotent. */
  void (*zero_output)(csc_device* dev);
  /** Optional: sets the command watchdog (0: off) before start; nonzero: not supported. */
  int (*set_command_timeout)(csc_device* dev, int64_t timeout_ns);
  /** Optional: output zero and hardware released (after open). */
  void (*close)(csc_device* dev);
  /** Frees `dev` (after close). */
  void (*destroy)(csc_device* dev);

  /* ---- version 2 ---- */
  /** Optional, real-time: blocks until the next tick of the device's servo loop after the
   *  last one returned, or until clock time timeout_at_ns (CLOCK_MONOTONIC). Returns an enum
   *  csc_servo_wait. Called only from the node's loop thread, between start and close, and only
   *  when info.servo_period_ns > 0. A tick that came while the node was busy is returned at
   *  once (the latest one; its index says how many were missed). A vendor call that cannot time
   *  out (a HIL task read) may block past timeout_at_ns: the driver documents it. */
  int (*wait_servo_tick)(csc_device* dev, int64_t timeout_at_ns, csc_servo_tick* tick);
} csc_device_plugin;

/** sizeof(csc_device_plugin) of a version-1 driver. */
#define CSC_DEVICE_PLUGIN_V1_SIZE offsetof(csc_device_plugin, wait_servo_tick)

/** The two symbols a driver library exports. */
typedef uint32_t (*csc_device_plugin_abi_version_fn)(void);
typedef const csc_device_plugin* (*csc_device_plugin_get_fn)(void);

#ifdef __cplusplus
}
#endif

#endif /* CSC_TELEOP_DEVICE_PLUGIN_H */
