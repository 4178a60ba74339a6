#include "quadsim/plant.h"

#include <cmath>
#include <sstream>
#include <stdexcept>

#include "quadsim/plant_impl.h"

namespace quadsim {
namespace {

void RequirePositive(const char* field, double v) {
  if (!(v > 0.0) || !std::isfinite(v)) {
    std::ostringstream os;
    os << "plant." << field << " must be a positive finite number, got " << v;
    throw std::invalid_argument(os.str());
  }
}

void RequireNonNegative(const char* field, double v) {
  if (!(v >= 0.0) || !std::isfinite(v)) {
    std::ostringstream os;
    os << "plant." << field << " must be a non-negative finite number, got " << v;
    throw std::invalid_argument(os.str());
  }
}

impl::LaneInput<double> ToLane(const PlantInput& u) {
  impl::LaneInput<double> in{};
  in.thrust = u.thrust_N;
  in.tau_x = u.torque_B[0];
  in.tau_y = u.torque_B[1];
  in.tau_z = u.torque_B[2];
  in.rotor_sum = u.rotor_speed_sum;
  for (int i = 0; i < 3; ++i) {
    in.fw[i] = u.wind_force_W[i];
    in.tw[i] = u.wind_torque_B[i];
  }
  return in;
}

}  // namespace

void PlantParams::Validate() const {
  RequirePositive("mass_kg", mass_kg);
  RequirePositive("arm_m", arm_m);
  RequirePositive("thrust_coeff", thrust_coeff);
  RequirePositive("drag_coeff", drag_coeff);
  RequirePositive("ixx", ixx);
  RequirePositive("iyy", iyy);
  RequirePositive("izz", izz);
  RequireNonNegative("rotor_inertia", rotor_inertia);
  RequireNonNegative("drag_x", drag_x);
  RequireNonNegative("drag_y", drag_y);
  RequireNonNegative("drag_z", drag_z);
  RequirePositive("gravity", gravity);
  RequirePositive("rotor_speed_max", rotor_speed_max);
  RequireNonNegative("rotor_speed_min", rotor_speed_min);
  if (!(rotor_speed_min < rotor_speed_max)) {
    std::ostringstream os;
    os << "plant.rotor_speed_min must be below rotor_speed_max " << rotor_speed_max << ", got " << rotor_speed_min;
    throw std::invalid_argument(os.str());
  }
  RequireNonNegative("motor_tau_up_s", motor_tau_up_s);
  RequireNonNegative("motor_tau_down_s", motor_tau_down_s);
}

void PlantParams::RequireHoverAuthority() const {
  // A plant that cannot hover, or only near full thrust, leaves no authority to control with: it
  // is refused here rather than flown to a "diverged" score.
  const double weight = mass_kg * gravity, max_thrust = 4.0 * thrust_coeff * rotor_speed_max * rotor_speed_max;
  if (weight > kMaxHoverThrustFraction * max_thrust) {
    std::ostringstream os;
    os << "plant.mass_kg " << mass_kg << ": hovering needs m g = " << weight << " N, " << 100.0 * weight / max_thrust
       << " % of the rotors' maximum thrust 4 b Omega_max^2 = " << max_thrust << " N (thrust_coeff " << thrust_coeff
       << ", rotor_speed_max " << rotor_speed_max << "); at most " << 100.0 * kMaxHoverThrustFraction
       << " % leaves authority to control with";
    throw std::invalid_argument(os.str());
  }
}

double PlantParams::HoverRotorSpeed() const {
  return std::sqrt(mass_kg * gravity / (4.0 * thrust_coeff));
}

MixerOutput Mix(const PlantParams& plant, double thrust_N, const std::array<double, 3>& torque_B) {
  impl::LaneMix<double> m;
  impl::MixLanes<double>(plant, impl::PlantConsts(plant), thrust_N, torque_B[0], torque_B[1], torque_B[2], &m);
  MixerOutput out;
  for (int i = 0; i < 4; ++i) out.rotor_speed[i] = m.w[i];
  out.thrust_N = m.thrust;
  out.torque_B = {m.tau_x, m.tau_y, m.tau_z};
  out.rotor_speed_sum = m.rotor_sum;
  out.saturated = m.saturated;
  return out;
}

void RotorsToWrench(const PlantParams& plant, const std::array<double, 4>& w, double* thrust_N,
                    std::array<double, 3>* torque_B) {
  const double s1 = w[0] * w[0], s2 = w[1] * w[1], s3 = w[2] * w[2], s4 = w[3] * w[3];
  *thrust_N = plant.thrust_coeff * (s1 + s2 + s3 + s4);
  (*torque_B)[0] = plant.arm_m * plant.thrust_coeff * (s3 - s1);
  (*torque_B)[1] = plant.arm_m * plant.thrust_coeff * (s4 - s2);
  (*torque_B)[2] = plant.drag_coeff * (-s1 + s2 - s3 + s4);
}

State Derivative(const PlantParams& plant, const State& x, const PlantInput& u) {
  impl::LaneState<double> in, out;
  for (int i = 0; i < 12; ++i) in.s[i] = x[i];
  impl::Deriv(plant, impl::PlantConsts(plant), in, ToLane(u), &out);
  State d;
  for (int i = 0; i < 12; ++i) d[i] = out.s[i];
  return d;
}

State Rk4Step(const PlantParams& plant, const State& x, const PlantInput& u, double dt_s) {
  impl::LaneState<double> s;
  for (int i = 0; i < 12; ++i) s.s[i] = x[i];
  impl::Rk4(plant, impl::PlantConsts(plant), &s, ToLane(u), dt_s);
  State out;
  for (int i = 0; i < 12; ++i) out[i] = s.s[i];
  return out;
}

}  // namespace quadsim
