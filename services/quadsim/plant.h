// The 12-state 6-DoF quadcopter of spec §1-2 (paper eqs. 5-8, z up), its rotor mixer and the
// fixed-step RK4 integrator. The functions here are the scalar entry points used by tests and
// tools; the batch kernel instantiates the same templates (plant_impl.h) over four lanes.
#pragma once

#include <array>
#include <string>
#include <vector>

namespace quadsim {

// The largest share of the rotors' maximum thrust that hovering may take (PlantParams::Validate).
constexpr double kMaxHoverThrustFraction = 0.8;

// The most rotors a plant may have (a hexarotor has 6; an octorotor would fit).
constexpr int kMaxRotors = 8;

// Where the rotors sit. "+" is spec §2's (eq. 8), the paper's: the default, and the only layout
// whose mixer is the closed form of eq. 8. The others are mixed through the allocation matrix
// (docs/model.md "Frames"). Rotor numbering and turning directions follow PX4's geometries.
enum class Frame { kPlus, kQuadX, kHexX };
const char* FrameName(Frame f);
Frame ParseFrame(const std::string& name);  // "+", "x", "hex-x"; throws std::invalid_argument

// One rotor of a custom layout, in the body frame (x forward, y left, z up). Its thrust is
// thrust_coeff Omega^2 along +z at (x, y); its reaction torque about z is sign torque_coeff Omega^2,
// and sign weighs it in the gyroscopic Omega_r of eq. 7 (spec §2: -Omega_1 + Omega_2 - ...).
struct Rotor {
  double x_m = 0, y_m = 0;
  double thrust_coeff = 0;  // b_i [N s^2]
  double torque_coeff = 0;  // d_i [N m s^2]
  int sign = 1;             // +1 or -1
  bool operator==(const Rotor&) const = default;
};

// Default values: Luukkonen 2011 (spec §2). Every field is an option of the scenario.
struct PlantParams {
  // Where the values came from (an airframe preset's name, "paper" by default); a label only.
  std::string airframe = "paper";
  double mass_kg = 0.468;
  double arm_m = 0.225;
  double thrust_coeff = 2.980e-6;  // b [N s^2]
  double drag_coeff = 1.140e-7;    // d [N m s^2]
  double ixx = 4.856e-3, iyy = 4.856e-3, izz = 8.801e-3;  // [kg m^2]
  double rotor_inertia = 3.357e-5;                         // Jr [kg m^2]
  double drag_x = 0.25, drag_y = 0.25, drag_z = 0.25;      // A [kg/s]
  double gravity = 9.81;                                   // [m/s^2]
  double rotor_speed_max = 1000.0;                         // Omega_max [rad/s]
  double rotor_speed_min = 0.0;                            // idle speed Omega_min [rad/s]
  // First-order rotor dynamics, Omega' = (Omega_cmd - Omega) / tau, with one time constant while
  // speeding up and another while slowing down (PX4's simulated motor model has both). 0 (the
  // default): the rotors reach the commanded speed at once, as in spec §2.
  double motor_tau_up_s = 0.0, motor_tau_down_s = 0.0;
  bool MotorLag() const { return motor_tau_up_s > 0 || motor_tau_down_s > 0; }
  // The layout: a frame built from arm_m, thrust_coeff and drag_coeff, or the rotors listed (which
  // then replace it).
  Frame frame = Frame::kPlus;
  std::vector<Rotor> rotors;
  // The rotors as flown: `rotors`, or the frame's.
  int Layout(Rotor* out) const;  // fills out[0 .. n), returns n <= kMaxRotors
  int NumRotors() const;
  bool SpecMixer() const { return frame == Frame::kPlus && rotors.empty(); }  // eq. 8's closed form
  // Sum over the rotors of b_i Omega_max^2 [N].
  double MaxThrust() const;

  // Throws std::invalid_argument naming the field and value when a parameter is not physical.
  void Validate() const;
  // Throws std::invalid_argument, with the weight and the maximum thrust, when hovering takes more
  // than kMaxHoverThrustFraction of the rotors' thrust. Jobs and quadsim's scenarios are checked
  // (jobspec::ToScenario); the kernel itself flies any valid plant (tests saturate on purpose).
  void RequireHoverAuthority() const;
  // Throws std::invalid_argument, naming the rotor, when a rotor's hover speed (its share of the
  // weight through the allocation) lies outside (rotor_speed_min, rotor_speed_max). Part of
  // RequireHoverAuthority.
  void RequireHoverAllocation() const;
  // Rotor speed at which four rotors carry the weight: sqrt(m g / (4 b)) (spec §2's "+" frame).
  double HoverRotorSpeed() const;
  // Each rotor's speed at hover: the allocation of (m g, 0, 0, 0) (HoverRotorSpeed for "+").
  std::array<double, kMaxRotors> HoverRotorSpeeds() const;
};

// An airframe preset (docs/model.md "Airframes"): "paper" (spec §2, the default), "x500" (PX4's
// X500 simulation model, quad x, 2.06 kg) or "crazyflie" (RotorS/CrazyS Crazyflie 2, quad x,
// 27 g); throws std::invalid_argument naming the others.
PlantParams AirframePreset(const std::string& name);

// State layout (spec §1): p_W (0-2), v_W (3-5), eta = (phi, theta, psi) (6-8), w_B (9-11).
using State = std::array<double, 12>;
enum StateIndex { kX = 0, kY, kZ, kVx, kVy, kVz, kPhi, kTheta, kPsi, kP, kQ, kR };

// What the plant receives for one integration step (zero-order hold).
struct PlantInput {
  double thrust_N = 0;                     // ft
  std::array<double, 3> torque_B{};        // tau
  double rotor_speed_sum = 0;              // Omega_r = -W1 + W2 - W3 + W4 (gyroscopic term)
  std::array<double, 3> wind_force_W{};    // f_w
  std::array<double, 3> wind_torque_B{};   // tau_w
};

// Rotor mixer (eq. 8 inverted). Requested (ft, tau) -> squared rotor speeds clamped to
// [0, Omega_max^2] -> the (ft, tau) those clamped speeds really produce.
struct MixerOutput {
  std::array<double, kMaxRotors> rotor_speed{};  // Omega_i [rad/s], the first NumRotors() of them
  double thrust_N = 0;
  std::array<double, 3> torque_B{};
  double rotor_speed_sum = 0;
  bool saturated = false;
};
MixerOutput Mix(const PlantParams& plant, double thrust_N, const std::array<double, 3>& torque_B);
// Forward map of eq. 8 from rotor speeds.
void RotorsToWrench(const PlantParams& plant, const std::array<double, kMaxRotors>& rotor_speed,
                    double* thrust_N, std::array<double, 3>* torque_B);

State Derivative(const PlantParams& plant, const State& x, const PlantInput& u);
State Rk4Step(const PlantParams& plant, const State& x, const PlantInput& u, double dt_s);

}  // namespace quadsim
