// A ros2_control-shaped effort controller around the ppc C API, and a replay harness.
//
// `PpcEffortController` has the lifecycle of a ros2_control controller: `on_configure`
// builds the controller from a scenario file (every allocation happens there),
// `on_activate` / `on_deactivate` start and stop it, and `update(time, period)` reads the
// state interfaces (the newest measurement that reached the controller, with the robot's
// stamp), calls `ppc_controller_update` and writes the effort command interfaces. Nothing is
// allocated in `update`. In a real controller the class would derive from
// controller_interface::ControllerInterface and bind the interfaces by name; here plain
// pointers stand in for them, so that the example builds without ROS.
//
// The harness replays a `trajectory.csv` written by `ppc run` with `sim.record_every=1`: at
// every row it serves the measurement the simulator delivered at that time (the state of
// `t - tau_s`, read with the simulator's delay-line rule: the sample within 1 ns, else linear
// interpolation, the initial state before the first sample), calls `update`, and writes the
// command. Since the controller is the same code fed the same numbers, the commands are the
// recorded `u` bit for bit (crates/capi/tests/c_programs.rs checks).
//
// Usage: ppc_ros2_control SCENARIO.toml TRAJECTORY.csv OUT.csv [KEY=VALUE...]
//
// Build (one line): c++ -std=c++17 -O2 -I crates/capi/include ppc_ros2_control.cpp
//   target/release/libppc_capi.a -lgcc_s -lutil -lrt -lpthread -lm -ldl -lc
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "ppc.h"

namespace demo {

// The return codes of ros2_control's lifecycle callbacks and of `update`.
enum class CallbackReturn { SUCCESS, FAILURE, ERROR };
enum class return_type { OK, ERROR };

// What the hardware interface exports to the controller: the newest measurement that has
// reached it (joint positions, velocities, and the robot's time at which they were measured),
// and the joints' effort commands.
struct StateInterfaces {
  const double* stamp;
  const double* position;
  const double* velocity;
};
struct CommandInterfaces {
  double* effort;
};

class PpcEffortController {
 public:
  PpcEffortController() = default;
  PpcEffortController(const PpcEffortController&) = delete;
  PpcEffortController& operator=(const PpcEffortController&) = delete;
  ~PpcEffortController() { ppc_controller_destroy(controller_); }

  // unconfigured -> inactive: builds the controller (validating the scenario) and sizes the
  // buffers.
  CallbackReturn on_configure(const std::string& scenario,
                              const std::vector<std::string>& overrides) {
    std::vector<const char*> set;
    for (const auto& o : overrides) set.push_back(o.c_str());
    char error[2048];
    PpcStatusRecord s = ppc_controller_from_scenario(scenario.c_str(), set.data(), set.size(),
                                                     &controller_, error, sizeof error);
    if (s.code != PPC_STATUS_OK) {
      std::fprintf(stderr, "on_configure: %s: %s\n", ppc_status_name(s.code), error);
      return CallbackReturn::ERROR;
    }
    dof_ = ppc_controller_dof(controller_);
    command_.assign(dof_, 0.0);
    return CallbackReturn::SUCCESS;
  }

  size_t dof() const { return dof_; }

  void assign_interfaces(StateInterfaces state, CommandInterfaces command) {
    state_ = state;
    command_interface_ = command;
  }

  // inactive -> active: zero command, no past output.
  CallbackReturn on_activate() {
    return ppc_controller_activate(controller_).code == PPC_STATUS_OK ? CallbackReturn::SUCCESS
                                                                      : CallbackReturn::ERROR;
  }

  // active -> inactive: the command is held.
  CallbackReturn on_deactivate() {
    return ppc_controller_deactivate(controller_).code == PPC_STATUS_OK
               ? CallbackReturn::SUCCESS
               : CallbackReturn::ERROR;
  }

  // One control cycle at the controller's `time` (seconds, the clock the robot stamps its
  // measurements with). `period` is the time since the last cycle (unused by the law: the
  // controller keeps its own history of its outputs). Allocation-free.
  return_type update(double time, double /*period*/) {
    last_ = ppc_controller_update(controller_, time, *state_.stamp, state_.position, dof_,
                                  state_.velocity, dof_);
    // On a failed update the command is the previous one (held), written all the same.
    ppc_controller_command(controller_, command_.data(), dof_);
    for (size_t i = 0; i < dof_; i++) command_interface_.effort[i] = command_[i];
    return last_.code == PPC_STATUS_OK || last_.code == PPC_STATUS_CLAMPED ? return_type::OK
                                                                            : return_type::ERROR;
  }

  PpcStatusRecord last_status() const { return last_; }

 private:
  PpcController* controller_ = nullptr;
  size_t dof_ = 0;
  std::vector<double> command_;
  StateInterfaces state_{};
  CommandInterfaces command_interface_{};
  PpcStatusRecord last_{};
};

}  // namespace demo

namespace {

// The columns of trajectory.csv that the replay needs.
struct Recorded {
  std::vector<double> t, tau_s;
  std::vector<std::vector<double>> x;  // per row: q_1..q_n, qdot_1..qdot_n
};

bool read_trajectory(const char* path, size_t n, Recorded& r) {
  std::ifstream in(path);
  if (!in) return false;
  std::string line;
  std::getline(in, line);
  std::vector<std::string> header;
  std::stringstream hs(line);
  for (std::string c; std::getline(hs, c, ',');) header.push_back(c);
  auto column = [&](const std::string& name) -> long {
    for (size_t i = 0; i < header.size(); i++)
      if (header[i] == name) return static_cast<long>(i);
    return -1;
  };
  long t_col = column("t"), tau_col = column("tau_s");
  std::vector<long> x_cols;
  for (const char* name : {"q_", "qdot_"})
    for (size_t i = 1; i <= n; i++) x_cols.push_back(column(name + std::to_string(i)));
  if (t_col < 0 || tau_col < 0) return false;
  for (long c : x_cols)
    if (c < 0) return false;
  std::vector<double> row;
  while (std::getline(in, line)) {
    row.clear();
    const char* p = line.c_str();
    while (*p) {
      char* end = nullptr;
      row.push_back(std::strtod(p, &end));  // shortest round-trip text: the exact double
      p = *end == ',' ? end + 1 : end;
      if (end == p && *p) return false;
    }
    r.t.push_back(row.at(t_col));
    r.tau_s.push_back(row.at(tau_col));
    std::vector<double> x;
    for (long c : x_cols) x.push_back(row.at(c));
    r.x.push_back(x);
  }
  return !r.t.empty();
}

// The state at `stamp` by the simulator's delay-line rule (ppc_control::DelayLine with
// linear interpolation): the initial state before the first sample, the sample itself within
// 1 ns, else the linear interpolation of the bracketing samples.
void delayed(const Recorded& r, size_t newest, double stamp, std::vector<double>& out) {
  const double tol = 1e-9;
  // `out` is bound to the controller's state interfaces: copied into, never reassigned.
  auto take = [&](const std::vector<double>& x) { std::copy(x.begin(), x.end(), out.begin()); };
  if (stamp < r.t[0] - tol) {
    take(r.x[0]);  // the pre-history is the initial state
    return;
  }
  if (stamp >= r.t[newest] - tol) {
    take(r.x[newest]);
    return;
  }
  size_t lo = 0, hi = newest;  // the largest j with t_j <= stamp + tol
  while (hi - lo > 1) {
    size_t mid = (lo + hi) / 2;
    if (r.t[mid] <= stamp + tol) lo = mid; else hi = mid;
  }
  double t0 = r.t[lo];
  if (stamp <= t0 + tol) {
    take(r.x[lo]);
    return;
  }
  double w = (stamp - t0) / (r.t[lo + 1] - t0);
  for (size_t i = 0; i < out.size(); i++) out[i] = r.x[lo][i] + w * (r.x[lo + 1][i] - r.x[lo][i]);
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 4) {
    std::fprintf(stderr, "usage: %s SCENARIO.toml TRAJECTORY.csv OUT.csv [KEY=VALUE...]\n",
                 argv[0]);
    return 2;
  }
  std::vector<std::string> overrides(argv + 4, argv + argc);
  demo::PpcEffortController controller;
  if (controller.on_configure(argv[1], overrides) != demo::CallbackReturn::SUCCESS) return 1;
  const size_t n = controller.dof();

  Recorded rec;
  if (!read_trajectory(argv[2], n, rec)) {
    std::fprintf(stderr, "cannot read the trajectory %s\n", argv[2]);
    return 1;
  }
  // The hardware side's buffers, bound to the controller's interfaces once.
  double stamp = 0.0;
  std::vector<double> measurement(2 * n), effort(n, 0.0);
  controller.assign_interfaces({&stamp, measurement.data(), measurement.data() + n},
                               {effort.data()});

  std::FILE* out = std::fopen(argv[3], "w");
  if (!out) {
    std::perror(argv[3]);
    return 1;
  }
  std::fprintf(out, "t");
  for (size_t i = 1; i <= n; i++) std::fprintf(out, ",u_%zu", i);
  std::fprintf(out, "\n");

  if (controller.on_activate() != demo::CallbackReturn::SUCCESS) return 1;
  int status = 0;
  double previous = 0.0;
  for (size_t k = 0; k < rec.t.size(); k++) {
    double t = rec.t[k];
    stamp = t - rec.tau_s[k];
    delayed(rec, k, stamp, measurement);
    if (controller.update(t, k == 0 ? 0.0 : t - previous) != demo::return_type::OK) {
      PpcStatusRecord s = controller.last_status();
      std::fprintf(stderr, "update at t = %.17g: %s (joint %d, value %.17g)\n", t,
                   ppc_status_name(s.code), s.joint, s.value);
      status = 3;
      break;
    }
    previous = t;
    std::fprintf(out, "%.17g", t);
    for (size_t i = 0; i < n; i++) std::fprintf(out, ",%.17g", effort[i]);
    std::fprintf(out, "\n");
  }
  std::fclose(out);

  // Deactivated, an update is refused (NOT_ACTIVE) and the command is held.
  std::vector<double> held = effort;
  controller.on_deactivate();
  if (controller.update(rec.t.back() + 1.0, 0.0) != demo::return_type::ERROR ||
      controller.last_status().code != PPC_STATUS_NOT_ACTIVE || effort != held) {
    std::fprintf(stderr, "an update after on_deactivate was not refused with the command held\n");
    status = 4;
  }
  std::printf("ppc_ros2_control: %zu updates of %zu joints, last u = (%.6f, %.6f)\n", rec.t.size(),
              n, held[0], n > 1 ? held[1] : 0.0);
  return status;
}
