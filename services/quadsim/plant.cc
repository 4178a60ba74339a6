#include "quadsim/plant.h"

#include <algorithm>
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

const char* FrameName(Frame f) {
  switch (f) {
    case Frame::kPlus: return "+";
    case Frame::kQuadX: return "x";
    case Frame::kHexX: return "hex-x";
  }
  return "?";
}

Frame ParseFrame(const std::string& name) {
  if (name == "+" || name == "plus") return Frame::kPlus;
  if (name == "x" || name == "quad-x") return Frame::kQuadX;
  if (name == "hex-x") return Frame::kHexX;
  throw std::invalid_argument("plant.frame must be '+', 'x' or 'hex-x', got '" + name + "'");
}

PlantParams AirframePreset(const std::string& name) {
  PlantParams p;
  if (name == "paper") return p;
  if (name == "x500") {
    // PX4-Autopilot Tools/simulation/gz/models/x500/model.sdf: base link 2.0 kg with its inertia,
    // four 0.016 kg rotors at (+-0.174, +-0.174) m, MulticopterMotorModel motorConstant 8.54858e-6
    // N s^2, momentConstant 0.016 m, maxRotVelocity 1000 rad/s, timeConstantUp 0.0125 s and
    // timeConstantDown 0.025 s, rotor inertia izz 2.65e-5 kg m^2. The model has no body drag; its
    // rotor drag (rotorDragCoefficient 8.06428e-5 kg/rad, per rotor and proportional to its speed,
    // in the rotor plane) is linearised at hover: A_xy = 4 x 8.06428e-5 x 769.6 rad/s.
    p.airframe = "x500";
    p.frame = Frame::kQuadX;
    p.mass_kg = 2.0 + 4 * 0.016076923076923075;
    p.ixx = p.iyy = 0.02166666666666667;
    p.izz = 0.04000000000000001;
    p.arm_m = 0.174 * std::sqrt(2.0);
    p.thrust_coeff = 8.54858e-06;
    p.drag_coeff = 0.016 * 8.54858e-06;
    p.rotor_inertia = 2.649858234714004e-05;
    p.rotor_speed_max = 1000.0;
    p.motor_tau_up_s = 0.0125;
    p.motor_tau_down_s = 0.025;
    p.drag_x = p.drag_y = 4 * 8.06428e-05 * std::sqrt(p.mass_kg * p.gravity / (4 * p.thrust_coeff));
    p.drag_z = 0;
    return p;
  }
  if (name == "crazyflie") {
    // rotors_simulator (ETH ASL) / CrazyS rotors_description/urdf/crazyflie2.xacro: body 0.025 kg
    // with its inertia, four 0.0005 kg rotors at 0.046 m on the diagonals, motor_constant
    // 1.28192e-8 N s^2, moment_constant 5.964552e-3 m, max_rot_velocity 2618 rad/s, time constants
    // 0.0125 s / 0.025 s. Rotor inertia: the file's rotor box (0.0225 x 0.007 m, 0.5 g) about its
    // axis, m (a^2 + b^2) / 12. Drag: the file's rotor drag coefficient is the larger models'
    // value unchanged (at 27 g it would make A / m = 27 1/s), so none is modelled: drag 0, the
    // conservative choice for a controller.
    p.airframe = "crazyflie";
    p.frame = Frame::kQuadX;
    p.mass_kg = 0.025 + 4 * 0.0005;
    p.ixx = p.iyy = 1.657171e-05;
    p.izz = 2.9261652e-05;
    p.arm_m = 0.046;
    p.thrust_coeff = 1.28192e-08;
    p.drag_coeff = 5.964552e-03 * 1.28192e-08;
    p.rotor_inertia = 0.0005 * (0.0225 * 0.0225 + 0.007 * 0.007) / 12;
    p.rotor_speed_max = 2618.0;
    p.motor_tau_up_s = 0.0125;
    p.motor_tau_down_s = 0.025;
    p.drag_x = p.drag_y = p.drag_z = 0;
    return p;
  }
  throw std::invalid_argument("plant.airframe must be 'paper', 'x500' or 'crazyflie', got '" + name + "'");
}

int PlantParams::Layout(Rotor* out) const {
  if (!rotors.empty()) {
    const int n = static_cast<int>(std::min<size_t>(rotors.size(), kMaxRotors));
    for (int i = 0; i < n; ++i) out[i] = rotors[static_cast<size_t>(i)];
    return n;
  }
  const double b = thrust_coeff, d = drag_coeff, l = arm_m;
  switch (frame) {
    case Frame::kPlus:
      // Eq. 8: tau_x = l b (W3^2 - W1^2), tau_y = l b (W4^2 - W2^2), tau_z = d (-W1^2 + W2^2 - W3^2 + W4^2).
      out[0] = {0, -l, b, d, -1};
      out[1] = {l, 0, b, d, 1};
      out[2] = {0, l, b, d, -1};
      out[3] = {-l, 0, b, d, 1};
      return 4;
    case Frame::kQuadX: {
      // PX4's quad x: 1 front right and 2 rear left turn counter-clockwise, 3 front left and 4 rear
      // right clockwise; a rotor turning counter-clockwise pushes the body clockwise (sign -1).
      const double h = l / std::sqrt(2.0);
      out[0] = {h, -h, b, d, -1};
      out[1] = {-h, h, b, d, -1};
      out[2] = {h, h, b, d, 1};
      out[3] = {-h, -h, b, d, 1};
      return 4;
    }
    case Frame::kHexX: {
      // Six arms 60 degrees apart with none on the x axis (30, 90, ..., 330 degrees), turning
      // directions alternating.
      for (int i = 0; i < 6; ++i) {
        const double a = (30.0 + 60.0 * i) * 3.14159265358979323846 / 180.0;
        out[i] = {l * std::cos(a), l * std::sin(a), b, d, i % 2 == 0 ? -1 : 1};
      }
      return 6;
    }
  }
  return 0;
}

int PlantParams::NumRotors() const {
  Rotor r[kMaxRotors];
  return Layout(r);
}

double PlantParams::MaxThrust() const {
  if (SpecMixer()) return 4.0 * thrust_coeff * rotor_speed_max * rotor_speed_max;
  Rotor r[kMaxRotors];
  const int n = Layout(r);
  double sum = 0;
  for (int i = 0; i < n; ++i) sum += r[i].thrust_coeff;
  return sum * rotor_speed_max * rotor_speed_max;
}

std::array<double, kMaxRotors> PlantParams::HoverRotorSpeeds() const {
  std::array<double, kMaxRotors> w{};
  if (SpecMixer()) {
    w.fill(0);
    for (int i = 0; i < 4; ++i) w[i] = HoverRotorSpeed();
    return w;
  }
  const impl::PlantConsts k(*this);
  for (int i = 0; i < k.num_rotors; ++i) w[i] = std::sqrt(std::max(0.0, k.alloc[i][0] * mass_kg * gravity));
  return w;
}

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
  if (rotors.size() == 1 || rotors.size() == 2 || rotors.size() == 3 || rotors.size() > static_cast<size_t>(kMaxRotors)) {
    throw std::invalid_argument("plant.rotor: give 4 to " + std::to_string(kMaxRotors) + " rotors (or none, for the frame's), got " +
                                std::to_string(rotors.size()));
  }
  for (size_t i = 0; i < rotors.size(); ++i) {
    const Rotor& r = rotors[i];
    const std::string f = "plant.rotor[" + std::to_string(i) + "]";
    if (!std::isfinite(r.x_m) || !std::isfinite(r.y_m)) {
      throw std::invalid_argument(f + ": x_m and y_m must be finite, got " + std::to_string(r.x_m) + ", " + std::to_string(r.y_m));
    }
    RequirePositive((f.substr(6) + ".thrust_coeff").c_str(), r.thrust_coeff);
    RequirePositive((f.substr(6) + ".torque_coeff").c_str(), r.torque_coeff);
    if (r.sign != 1 && r.sign != -1) {
      throw std::invalid_argument(f + ".sign must be 1 or -1, got " + std::to_string(r.sign));
    }
  }
  if (!SpecMixer() && !impl::PlantConsts(*this).allocation_ok) {
    throw std::invalid_argument(std::string("plant: the rotor layout (frame ") + FrameName(frame) + ", " +
                                std::to_string(NumRotors()) +
                                " rotors) cannot produce every thrust and torque: its allocation matrix is singular");
  }
}

void PlantParams::RequireHoverAuthority() const {
  // A plant that cannot hover, or only near full thrust, leaves no authority to control with: it
  // is refused here rather than flown to a "diverged" score.
  const double weight = mass_kg * gravity, max_thrust = MaxThrust();
  if (weight > kMaxHoverThrustFraction * max_thrust) {
    std::ostringstream os;
    os << "plant.mass_kg " << mass_kg << ": hovering needs m g = " << weight << " N, " << 100.0 * weight / max_thrust
       << " % of the rotors' maximum thrust sum b_i Omega_max^2 = " << max_thrust << " N (" << NumRotors()
       << " rotors, thrust_coeff " << thrust_coeff << ", rotor_speed_max " << rotor_speed_max << "); at most "
       << 100.0 * kMaxHoverThrustFraction << " % leaves authority to control with";
    throw std::invalid_argument(os.str());
  }
  // Then each rotor's share of it.
  RequireHoverAllocation();
}

void PlantParams::RequireHoverAllocation() const {
  // Each rotor's share of the hover (the allocation of (m g, 0, 0, 0)) must be a speed it can
  // turn at: a layout that needs a negative squared speed, or one beyond the limits, cannot hover
  // level however the gains are tuned.
  const impl::PlantConsts k(*this);
  Rotor r[kMaxRotors];
  Layout(r);
  for (int i = 0; i < k.num_rotors; ++i) {
    const double sq = SpecMixer() ? mass_kg * gravity / (4 * thrust_coeff) : k.alloc[i][0] * mass_kg * gravity;
    if (!(sq > rotor_speed_min * rotor_speed_min) || !(sq < rotor_speed_max * rotor_speed_max)) {
      std::ostringstream os;
      os << "plant: rotor " << i + 1 << " (at x " << r[i].x_m << ", y " << r[i].y_m << " m) would hover at "
         << (sq > 0 ? std::sqrt(sq) : -std::sqrt(-sq)) << " rad/s"
         << (sq > 0 ? "" : " (a negative squared speed: the layout cannot balance the weight)")
         << ", outside its range (rotor_speed_min " << rotor_speed_min << ", rotor_speed_max " << rotor_speed_max << ")";
      throw std::invalid_argument(os.str());
    }
  }
}

double PlantParams::HoverRotorSpeed() const {
  return std::sqrt(mass_kg * gravity / (4.0 * thrust_coeff));
}

MixerOutput Mix(const PlantParams& plant, double thrust_N, const std::array<double, 3>& torque_B) {
  impl::LaneMix<double> m;
  const impl::PlantConsts kc(plant);
  impl::MixLanes<double>(plant, kc, thrust_N, torque_B[0], torque_B[1], torque_B[2], &m);
  MixerOutput out;
  for (int i = 0; i < kc.num_rotors; ++i) out.rotor_speed[i] = m.w[i];
  out.thrust_N = m.thrust;
  out.torque_B = {m.tau_x, m.tau_y, m.tau_z};
  out.rotor_speed_sum = m.rotor_sum;
  out.saturated = m.saturated;
  return out;
}

void RotorsToWrench(const PlantParams& plant, const std::array<double, kMaxRotors>& w, double* thrust_N,
                    std::array<double, 3>* torque_B) {
  impl::LaneMix<double> m;
  impl::RotorWrench<double>(plant, impl::PlantConsts(plant), w.data(), &m);
  *thrust_N = m.thrust;
  *torque_B = {m.tau_x, m.tau_y, m.tau_z};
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
