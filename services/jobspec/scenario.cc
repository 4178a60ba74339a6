#include <google/protobuf/io/tokenizer.h>
#include <google/protobuf/text_format.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <vector>

#include "jobspec/jobspec.h"

namespace jobspec {
namespace {

class Collector : public google::protobuf::io::ErrorCollector {
 public:
  explicit Collector(std::string origin) : origin_(std::move(origin)) {}
  void AddError(int line, int column, const std::string& message) override {
    if (first_.empty()) {
      first_ = origin_ + ":" + std::to_string(line + 1) + ":" + std::to_string(column + 1) + ": " +
               message;
      line_ = line;
    }
  }
  int line() const { return line_; }
  const std::string& first() const { return first_; }

 private:
  std::string origin_;
  std::string first_;
  int line_ = -1;
};

// The text of a line, trimmed, so that a type error shows the field it is about.
std::string SourceLine(const std::string& text, int line) {
  size_t pos = 0;
  for (int i = 0; i < line && pos != std::string::npos; ++i) {
    pos = text.find('\n', pos);
    if (pos != std::string::npos) ++pos;
  }
  if (pos == std::string::npos || pos >= text.size()) return "";
  std::string s = text.substr(pos, text.find('\n', pos) - pos);
  const size_t b = s.find_first_not_of(" \t");
  if (b == std::string::npos) return "";
  s = s.substr(b);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\r')) s.pop_back();
  return s.size() > 120 ? s.substr(0, 120) + "..." : s;
}

// Text format takes any bytes in a string field, but the binary form the coordinator sends to the
// workers refuses a string that is not UTF-8: such a job would be accepted and then fail on every
// worker. So every string, at any depth, is checked where the text is read, and refused by path.
void RequireUtf8(const google::protobuf::Message& msg, const std::string& origin) {
  try {
    CheckStrings(msg, "", JobLimits{}.max_string_bytes);
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(origin + ": " + e.what());
  }
}

template <class Msg>
Msg ParseText(const std::string& text, const std::string& origin) {
  Msg msg;
  google::protobuf::TextFormat::Parser parser;
  Collector errors(origin);
  parser.RecordErrorsTo(&errors);
  if (!parser.ParseFromString(text, &msg)) {
    if (errors.first().empty()) throw std::invalid_argument(origin + ": cannot be parsed");
    const std::string src = SourceLine(text, errors.line());
    throw std::invalid_argument(src.empty() ? errors.first() : errors.first() + " (in: " + src + ")");
  }
  RequireUtf8(msg, origin);
  return msg;
}

quadsim::AxisReference ToAxis(const tuner::v1::AxisReference& pb, const std::string& field) {
  using K = quadsim::TrajectoryTerm::Kind;
  quadsim::AxisReference a;
  for (int i = 0; i < pb.term_size(); ++i) {
    const auto& t = pb.term(i);
    quadsim::TrajectoryTerm q;
    switch (t.kind_case()) {
      case tuner::v1::TrajectoryTerm::kConstant:
        q = {K::kConstant, t.constant(), 0, 0, 0};
        break;
      case tuner::v1::TrajectoryTerm::kStep:
        q = {K::kStep, t.step().height(), t.step().t0_s(), 0, 0};
        break;
      case tuner::v1::TrajectoryTerm::kRamp:
        q = {K::kRamp, t.ramp().slope(), t.ramp().t0_s(), 0, 0};
        break;
      case tuner::v1::TrajectoryTerm::kSine:
        q = {K::kSine, t.sine().amplitude(), 0, t.sine().omega_rad_s(), t.sine().phase_rad()};
        break;
      case tuner::v1::TrajectoryTerm::kCosine:
        q = {K::kCosine, t.cosine().amplitude(), 0, t.cosine().omega_rad_s(), t.cosine().phase_rad()};
        break;
      default:
        throw std::invalid_argument(field + ".term[" + std::to_string(i) +
                                    "] is empty; give constant, step, ramp, sine or cosine");
    }
    a.terms.push_back(q);
  }
  for (const auto& w : pb.waypoint()) a.waypoints.push_back({w.t_s(), w.value()});
  return a;
}

bool AxisGiven(const tuner::v1::AxisReference& a) { return a.term_size() > 0 || a.waypoint_size() > 0; }

}  // namespace

tuner::v1::JobSpec ParseJobText(const std::string& text, const std::string& origin) {
  return ParseText<tuner::v1::JobSpec>(text, origin);
}

tuner::v1::Scenario ParseScenarioText(const std::string& text, const std::string& origin) {
  return ParseText<tuner::v1::Scenario>(text, origin);
}

std::string WithStart(const std::string& job_text, const std::string& origin, const std::vector<double>& start) {
  tuner::v1::JobSpec pb = ParseJobText(job_text, origin);
  pb.mutable_optimizer()->clear_start();
  pb.mutable_optimizer()->mutable_start()->Add(start.begin(), start.end());
  google::protobuf::TextFormat::Printer printer;
  printer.SetUseShortRepeatedPrimitives(true);
  std::string out;
  printer.PrintToString(pb, &out);
  return out;
}

tuner::v1::OptimizerSpec ParseOptimizerText(const std::string& text, const std::string& origin) {
  return ParseText<tuner::v1::OptimizerSpec>(text, origin);
}

std::string ReadFile(const std::string& path, size_t max_bytes) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::invalid_argument("cannot open file '" + path + "'");
  // Read at most one byte past the limit, so that a device or a pipe without end (/dev/zero)
  // is refused instead of filling memory.
  std::string out;
  char buf[65536];
  while (in && out.size() <= max_bytes) {
    in.read(buf, static_cast<std::streamsize>(std::min(sizeof buf, max_bytes + 1 - out.size())));
    out.append(buf, static_cast<size_t>(in.gcount()));
  }
  if (out.size() > max_bytes) {
    throw std::invalid_argument("file '" + path + "' is larger than the limit for input files (" +
                                std::to_string(max_bytes) + " bytes)");
  }
  return out;
}

// Sets the options that `c` gives and keeps the others. `owner` is "scenario[i]", or empty for the
// job's own controller { }.
void ApplyControllerOptions(const tuner::v1::ControllerOptions& c, const std::string& owner,
                            quadsim::ControllerOptions* out) {
  const std::string field = owner.empty() ? "controller" : owner + ".controller";
  const std::string prefix = owner.empty() ? "" : owner + ".";
  if (c.has_tilt_max_rad()) out->tilt_max_rad = c.tilt_max_rad();
  if (c.integral_max_size() == 1) {
    out->integral_max.fill(c.integral_max(0));
  } else if (c.integral_max_size() == 6) {
    for (int i = 0; i < 6; ++i) out->integral_max[i] = c.integral_max(i);
  } else if (c.integral_max_size() != 0) {
    throw std::invalid_argument(field + ".integral_max has " + std::to_string(c.integral_max_size()) +
                                " values; give 1 (every channel) or 6");
  }
  if (c.has_control_divider()) out->control_divider = static_cast<int>(c.control_divider());
  if (c.has_delay_periods()) {
    if (c.delay_periods() > static_cast<uint32_t>(quadsim::kMaxDelayPeriods)) {
      throw std::invalid_argument(field + ".delay_periods must be at most " + std::to_string(quadsim::kMaxDelayPeriods) +
                                  ", got " + std::to_string(c.delay_periods()));
    }
    out->delay_periods = static_cast<int>(c.delay_periods());
  }
  if (c.has_estimator_cutoff_hz()) out->estimator_cutoff_hz = c.estimator_cutoff_hz();
  if (c.has_rate_cutoff_hz()) out->rate_cutoff_hz = c.rate_cutoff_hz();
  if (c.has_d_cutoff_hz()) out->d_cutoff_hz = c.d_cutoff_hz();
  const auto& m = c.model();
#define TUNER_MODEL_FIELD(name) \
  if (m.has_##name()) out->model.name = m.name();
  TUNER_MODEL_FIELD(mass_kg)
  TUNER_MODEL_FIELD(ixx)
  TUNER_MODEL_FIELD(iyy)
  TUNER_MODEL_FIELD(izz)
  TUNER_MODEL_FIELD(drag_x)
  TUNER_MODEL_FIELD(drag_y)
  TUNER_MODEL_FIELD(drag_z)
  TUNER_MODEL_FIELD(thrust_coeff)
#undef TUNER_MODEL_FIELD
  try {
    if (!c.anti_windup().empty()) out->anti_windup = quadsim::ParseAntiWindup(c.anti_windup());
    if (!c.feedforward().empty()) out->feedforward = quadsim::ParseFeedforward(c.feedforward());
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(prefix + e.what());
  }
}

quadsim::Scenario ToScenario(const tuner::v1::Scenario& pb, const std::string& field,
                             const quadsim::ControllerOptions& controller_defaults) {
  quadsim::Scenario s;
  s.controller = controller_defaults;
  s.name = pb.name().empty() ? (pb.trajectory().preset().empty() ? "custom" : pb.trajectory().preset())
                             : pb.name();
  try {
    if (!pb.trajectory().preset().empty()) {
      s.trajectory = quadsim::PresetTrajectory(pb.trajectory().preset());
    }
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(field + ".trajectory.preset: " + e.what());
  }
  const tuner::v1::AxisReference* axes[4] = {&pb.trajectory().x(), &pb.trajectory().y(),
                                             &pb.trajectory().z(), &pb.trajectory().yaw()};
  const char* names[4] = {"x", "y", "z", "yaw"};
  for (int i = 0; i < 4; ++i) {
    if (AxisGiven(*axes[i])) {
      s.trajectory.axis[i] = ToAxis(*axes[i], field + ".trajectory." + names[i]);
    }
  }
  if (pb.has_t_final_s()) s.t_final_s = pb.t_final_s();
  if (pb.has_dt_s()) s.dt_s = pb.dt_s();
  if (pb.wind_preset() == "paper") {
    s.wind = quadsim::PaperWindPulses();
  } else if (!pb.wind_preset().empty() && pb.wind_preset() != "none") {
    throw std::invalid_argument(field + ".wind_preset '" + pb.wind_preset() +
                                "' is unknown; expected paper or none");
  }
  for (const auto& w : pb.wind()) {
    quadsim::WindPulse p;
    p.start_s = w.start_s();
    p.duration_s = w.duration_s();
    p.force_W = {w.force_w().x(), w.force_w().y(), w.force_w().z()};
    p.torque_B = {w.torque_b().x(), w.torque_b().y(), w.torque_b().z()};
    s.wind.push_back(p);
  }
  const auto& n = pb.noise();
  if (n.preset() == "paper") {
    s.noise = quadsim::PaperNoise(1);
  } else if (!n.preset().empty() && n.preset() != "none") {
    throw std::invalid_argument(field + ".noise.preset '" + n.preset() +
                                "' is unknown; expected paper or none");
  }
  if (n.has_position_m()) s.noise.position_m = n.position_m();
  if (n.has_velocity_m_s()) s.noise.velocity_m_s = n.velocity_m_s();
  if (n.has_angle_rad()) s.noise.angle_rad = n.angle_rad();
  if (n.has_rate_rad_s()) s.noise.rate_rad_s = n.rate_rad_s();
  if (n.has_seed()) s.noise.seed = n.seed();

  const auto& p = pb.plant();
  quadsim::PlantParams& q = s.plant;
  try {
    if (!p.airframe().empty()) q = quadsim::AirframePreset(p.airframe());
    if (!p.frame().empty()) q.frame = quadsim::ParseFrame(p.frame());
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(field + "." + e.what());
  }
  for (const auto& r : p.rotor()) q.rotors.push_back({r.x_m(), r.y_m(), r.thrust_coeff(), r.torque_coeff(), r.sign()});
#define TUNER_PLANT_FIELD(name) \
  if (p.has_##name()) q.name = p.name();
  TUNER_PLANT_FIELD(mass_kg)
  TUNER_PLANT_FIELD(arm_m)
  TUNER_PLANT_FIELD(thrust_coeff)
  TUNER_PLANT_FIELD(drag_coeff)
  TUNER_PLANT_FIELD(ixx)
  TUNER_PLANT_FIELD(iyy)
  TUNER_PLANT_FIELD(izz)
  TUNER_PLANT_FIELD(rotor_inertia)
  TUNER_PLANT_FIELD(drag_x)
  TUNER_PLANT_FIELD(drag_y)
  TUNER_PLANT_FIELD(drag_z)
  TUNER_PLANT_FIELD(gravity)
  TUNER_PLANT_FIELD(rotor_speed_max)
  TUNER_PLANT_FIELD(rotor_speed_min)
  TUNER_PLANT_FIELD(motor_tau_up_s)
  TUNER_PLANT_FIELD(motor_tau_down_s)
#undef TUNER_PLANT_FIELD

  ApplyControllerOptions(pb.controller(), field, &s.controller);

  const auto& w = pb.weights();
  if (w.has_itae_x()) s.weights.itae[0] = w.itae_x();
  if (w.has_itae_y()) s.weights.itae[1] = w.itae_y();
  if (w.has_itae_z()) s.weights.itae[2] = w.itae_z();
  if (w.has_itae_phi()) s.weights.itae[3] = w.itae_phi();
  if (w.has_itae_theta()) s.weights.itae[4] = w.itae_theta();
  if (w.has_itae_psi()) s.weights.itae[5] = w.itae_psi();
  if (w.has_energy()) s.weights.energy = w.energy();

  try {
    s.Validate();
    s.plant.RequireHoverAuthority();
  } catch (const std::invalid_argument& e) {
    // The quadsim messages start with "scenario." / "plant." / "controller."; anchor them here.
    std::string msg = e.what();
    if (msg.rfind("scenario.", 0) == 0) msg = msg.substr(9);
    throw std::invalid_argument(field + "." + msg);
  }
  return s;
}

}  // namespace jobspec
