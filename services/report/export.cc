#include "report/export.h"

#include <google/protobuf/descriptor.h>
#include <google/protobuf/util/json_util.h>

#include <cctype>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <stdexcept>

#include "common/json_writer.h"
#include "quadsim/controller.h"
#include "quadsim/tuning_space.h"
#include "report/report.h"

namespace report {
namespace {

namespace pb = google::protobuf;

std::string Shortest(double v) {
  if (std::isnan(v)) return ".nan";
  if (std::isinf(v)) return v > 0 ? ".inf" : "-.inf";
  char buf[40];
  auto res = std::to_chars(buf, buf + sizeof buf, v);
  std::string s(buf, res.ptr);
  // Keep a float recognisable as one in YAML and C (1 -> 1.0).
  if (s.find_first_of(".eE") == std::string::npos) s += ".0";
  return s;
}

// A double as a C constant expression: HUGE_VAL (C89's <math.h>) for an infinity, which an
// integral limit may be ("no clamp").
std::string CNumber(double v) {
  if (std::isinf(v)) return v > 0 ? "HUGE_VAL" : "-HUGE_VAL";
  if (std::isnan(v)) throw std::invalid_argument("export: a C header cannot carry NaN");
  return Shortest(v);
}

std::string Quoted(const std::string& s) {
  std::string o = "\"";
  for (unsigned char c : s) {
    if (c == '"' || c == '\\') {
      o += '\\';
      o += static_cast<char>(c);
    } else if (c == '\n') {
      o += "\\n";
    } else if (c < 0x20) {
      char buf[8];
      std::snprintf(buf, sizeof buf, "\\x%02x", c);
      o += buf;
    } else {
      o += static_cast<char>(c);
    }
  }
  return o + "\"";
}

// A YAML document tree: a scalar (already rendered), a mapping or a sequence.
struct Node {
  enum Kind { kScalar, kMap, kSeq } kind = kScalar;
  std::string scalar;
  std::vector<std::pair<std::string, Node>> map;
  std::vector<Node> seq;
};

Node Scalar(std::string s) {
  Node n;
  n.scalar = std::move(s);
  return n;
}

Node FromValue(const pb::Value& v) {
  Node n;
  switch (v.kind_case()) {
    case pb::Value::kNumberValue: return Scalar(Shortest(v.number_value()));
    case pb::Value::kStringValue: return Scalar(Quoted(v.string_value()));
    case pb::Value::kBoolValue: return Scalar(v.bool_value() ? "true" : "false");
    case pb::Value::kStructValue:
      n.kind = Node::kMap;
      // Struct's map has no order; sort for a stable file.
      {
        std::vector<std::string> keys;
        for (const auto& [k, _] : v.struct_value().fields()) keys.push_back(k);
        std::sort(keys.begin(), keys.end());
        for (const auto& k : keys) n.map.emplace_back(k, FromValue(v.struct_value().fields().at(k)));
      }
      return n;
    case pb::Value::kListValue:
      n.kind = Node::kSeq;
      for (const auto& e : v.list_value().values()) n.seq.push_back(FromValue(e));
      return n;
    default: return Scalar("null");
  }
}

Node FromMessage(const pb::Message& m);

Node FieldScalar(const pb::Message& m, const pb::FieldDescriptor* f, int i) {
  const pb::Reflection* r = m.GetReflection();
  using F = pb::FieldDescriptor;
  const bool rep = f->is_repeated();
  switch (f->cpp_type()) {
    case F::CPPTYPE_DOUBLE: return Scalar(Shortest(rep ? r->GetRepeatedDouble(m, f, i) : r->GetDouble(m, f)));
    case F::CPPTYPE_FLOAT: return Scalar(Shortest(rep ? r->GetRepeatedFloat(m, f, i) : r->GetFloat(m, f)));
    case F::CPPTYPE_INT32: return Scalar(std::to_string(rep ? r->GetRepeatedInt32(m, f, i) : r->GetInt32(m, f)));
    case F::CPPTYPE_INT64: return Scalar(std::to_string(rep ? r->GetRepeatedInt64(m, f, i) : r->GetInt64(m, f)));
    case F::CPPTYPE_UINT32: return Scalar(std::to_string(rep ? r->GetRepeatedUInt32(m, f, i) : r->GetUInt32(m, f)));
    case F::CPPTYPE_UINT64: return Scalar(std::to_string(rep ? r->GetRepeatedUInt64(m, f, i) : r->GetUInt64(m, f)));
    case F::CPPTYPE_BOOL: return Scalar((rep ? r->GetRepeatedBool(m, f, i) : r->GetBool(m, f)) ? "true" : "false");
    case F::CPPTYPE_STRING: return Scalar(Quoted(rep ? r->GetRepeatedString(m, f, i) : r->GetString(m, f)));
    case F::CPPTYPE_ENUM: return Scalar(rep ? r->GetRepeatedEnum(m, f, i)->name() : r->GetEnum(m, f)->name());
    case F::CPPTYPE_MESSAGE:
      return FromMessage(rep ? r->GetRepeatedMessage(m, f, i) : r->GetMessage(m, f));
  }
  return Scalar("null");
}

// Every field of the schema in declaration order, defaults included, so that a reader of the
// file sees the whole record.
Node FromMessage(const pb::Message& m) {
  if (m.GetDescriptor()->full_name() == "google.protobuf.Value") {
    return FromValue(static_cast<const pb::Value&>(m));
  }
  Node n;
  n.kind = Node::kMap;
  const pb::Descriptor* d = m.GetDescriptor();
  const pb::Reflection* r = m.GetReflection();
  for (int k = 0; k < d->field_count(); ++k) {
    const pb::FieldDescriptor* f = d->field(k);
    if (f->is_repeated()) {
      Node s;
      s.kind = Node::kSeq;
      for (int i = 0; i < r->FieldSize(m, f); ++i) s.seq.push_back(FieldScalar(m, f, i));
      n.map.emplace_back(f->name(), std::move(s));
    } else if (f->cpp_type() == pb::FieldDescriptor::CPPTYPE_MESSAGE && !r->HasField(m, f)) {
      n.map.emplace_back(f->name(), Scalar("null"));
    } else {
      n.map.emplace_back(f->name(), FieldScalar(m, f, 0));
    }
  }
  return n;
}

bool AllScalars(const Node& n) {
  for (const auto& e : n.seq) {
    if (e.kind != Node::kScalar) return false;
  }
  return true;
}

void Write(const Node& n, int indent, std::string& out) {
  const std::string pad(indent, ' ');
  if (n.kind == Node::kMap) {
    for (const auto& [k, v] : n.map) {
      out += pad + k + ":";
      if (v.kind == Node::kScalar) {
        out += " " + v.scalar + "\n";
      } else if (v.kind == Node::kMap && v.map.empty()) {
        out += " {}\n";
      } else if (v.kind == Node::kSeq && AllScalars(v)) {
        out += " [";
        for (size_t i = 0; i < v.seq.size(); ++i) out += (i ? ", " : "") + v.seq[i].scalar;
        out += "]\n";
      } else {
        out += "\n";
        Write(v, indent + 2, out);
      }
    }
  } else if (n.kind == Node::kSeq) {
    for (const auto& e : n.seq) {
      if (e.kind == Node::kScalar) {
        out += pad + "- " + e.scalar + "\n";
        continue;
      }
      // A mapping or sequence item: render it two deeper and put the dash into the first line's
      // indentation.
      std::string item;
      if (e.kind == Node::kSeq && AllScalars(e)) {
        item = pad + "  [";
        for (size_t i = 0; i < e.seq.size(); ++i) item += (i ? ", " : "") + e.seq[i].scalar;
        item += "]\n";
      } else {
        Write(e, indent + 2, item);
      }
      if (item.empty()) item = pad + "  {}\n";
      item.replace(indent, 2, "- ");
      out += item;
    }
  } else {
    out += pad + n.scalar + "\n";
  }
}

std::string Upper(std::string s) {
  for (char& c : s) c = std::isalnum(static_cast<unsigned char>(c)) ? std::toupper(static_cast<unsigned char>(c)) : '_';
  return s;
}

std::string CommentSafe(std::string s) {
  for (size_t p; (p = s.find("*/")) != std::string::npos;) s.replace(p, 2, "* /");
  for (char& c : s) {
    if (c == '\n') c = ' ';
  }
  return s;
}

}  // namespace

ExportFormat ParseExportFormat(const std::string& text, const std::string& field) {
  if (text == "json") return ExportFormat::kJson;
  if (text == "yaml") return ExportFormat::kYaml;
  if (text == "c-header") return ExportFormat::kCHeader;
  throw std::invalid_argument(field + ": '" + text + "' is not an export format (json, yaml, c-header)");
}

tuner::v1::ExportedControllerOptions ControllerOptionsOf(const quadsim::Scenario& scenario) {
  tuner::v1::ExportedControllerOptions c;
  c.set_tilt_max_rad(scenario.controller.tilt_max_rad);
  for (double v : scenario.controller.integral_max) c.add_integral_max(v);
  c.set_control_divider(static_cast<unsigned>(scenario.controller.control_divider));
  c.set_dt_s(scenario.dt_s);
  c.set_anti_windup(quadsim::AntiWindupName(scenario.controller.anti_windup));
  c.set_feedforward(quadsim::FeedforwardName(scenario.controller.feedforward));
  // What the controller believes (its model), which is what a flight controller must be given.
  const quadsim::BelievedModel m = quadsim::BelievedModelOf(scenario.plant, scenario.controller);
  c.set_mass_kg(m.mass_kg);
  c.set_gravity_m_s2(scenario.plant.gravity);
  for (double v : m.inertia) c.add_inertia_kg_m2(v);
  for (double v : m.drag) c.add_drag_per_mass(v / m.mass_kg);
  c.set_d_cutoff_hz(scenario.controller.d_cutoff_hz);
  return c;
}

ExportSource FlightExportSource(const quadsim::Scenario& scenario, const quadsim::TuningSpace& space,
                                const quadsim::Params& params, const quadsim::DetailedResult& r) {
  ExportSource in;
  in.source = "quadsim";
  in.name = scenario.name;
  in.tuning_preset = space.preset();
  in.best_f = r.metrics.f;
  in.evaluations = 1;
  in.params.assign(params.begin(), params.end());
  in.free_names = space.FreeNames();
  in.has_controller = true;
  in.controller = ControllerOptionsOf(scenario);
  common::JsonWriter mw;
  mw.BeginArray().BeginObject().Field("scenario", scenario.name).Key("result");
  WriteDetailedJson(mw, r);
  mw.EndObject().EndArray();
  in.metrics_json = mw.str();
  return in;
}

tuner::v1::ControllerExport MakeExport(const ExportSource& in) {
  if (in.params.size() != static_cast<size_t>(quadsim::kNumParams)) {
    throw std::invalid_argument("export: " + std::to_string(in.params.size()) + " parameters given, the cascade has " +
                                std::to_string(quadsim::kNumParams));
  }
  tuner::v1::ControllerExport e;
  e.set_source(in.source);
  e.set_job_id(in.job_id);
  e.set_name(in.name);
  e.set_tuning_preset(in.tuning_preset);
  e.set_best_f(in.best_f);
  e.set_evaluations(in.evaluations);
  std::vector<bool> free(quadsim::kNumParams, false);
  for (const auto& n : in.free_names) {
    const int i = quadsim::ParamIndex(n);
    if (i >= 0) free[i] = true;
  }
  for (int i = 0; i < quadsim::kNumParams; ++i) {
    auto* p = e.add_parameters();
    p->set_index(i);
    p->set_name(quadsim::ParamName(i));
    p->set_channel(quadsim::ChannelName(i / quadsim::kParamsPerChannel));
    p->set_term(p->name().substr(p->channel().size() + 1));
    p->set_value(in.params[i]);
    p->set_free(free[i]);
  }
  if (in.has_controller) *e.mutable_controller() = in.controller;
  if (!in.metrics_json.empty()) {
    const auto st = pb::util::JsonStringToMessage(in.metrics_json, e.mutable_metrics());
    if (!st.ok()) throw std::invalid_argument("export: the metrics are not JSON: " + std::string(st.message()));
  }
  return e;
}

std::string ExportJson(const tuner::v1::ControllerExport& e) {
  pb::util::JsonPrintOptions o;
  o.add_whitespace = true;
  o.always_print_primitive_fields = true;
  o.preserve_proto_field_names = true;
  std::string out;
  const auto st = pb::util::MessageToJsonString(e, &out, o);
  if (!st.ok()) throw std::logic_error("export: JSON printing failed: " + std::string(st.message()));
  return out;
}

std::string ExportYaml(const tuner::v1::ControllerExport& e) {
  std::string out = "# tuned NLPID controller (tuner.v1.ControllerExport, idl/export.proto)\n";
  Write(FromMessage(e), 0, out);
  return out;
}

std::string ExportCHeader(const tuner::v1::ControllerExport& e) {
  const std::string guard = "NLPID_GAINS_" + Upper(e.name().empty() ? "controller" : e.name()) + "_H";
  std::string o;
  o += "/* Tuned parameters of the cascaded nonlinear PID (NLPID) controller.\n";
  o += " * Source: " + CommentSafe(e.source()) + (e.job_id().empty() ? "" : " job " + CommentSafe(e.job_id())) +
       " (" + CommentSafe(e.name()) + "), tuning space " + CommentSafe(e.tuning_preset()) +
       ", objective f = " + Shortest(e.best_f()) + ".\n";
  o += " *\n";
  o += " * Each channel c in (x, y, z, phi, theta, psi) applies eq. 27 to its error e:\n";
  o += " *   u = F_1(e) + F_2(de/dt) + F_3(integral of e),\n";
  o += " *   F_j(b) = K_j(b) |b|^alpha_j sign(b),  K_j(b) = K_j1 + K_j2 / (1 + exp(mu_j b^2)).\n";
  o += " * x and y give the attitude setpoints, z the thrust, phi/theta/psi the torques\n";
  o += " * (docs/model.md; docs/interface.md maps them to a position/attitude split).\n";
  o += " * Units: SI (m, rad, s). A channel's output is an acceleration (x, y, z: m/s^2;\n";
  o += " * phi, theta, psi: rad/s^2) added to the reference's feed-forward; the thrust is\n";
  o += " * m (g + U_z) / (cos phi cos theta) and the torques are I U_eta.\n";
  o += " */\n";
  o += "#ifndef " + guard + "\n#define " + guard + "\n\n";
  o += "#include <math.h> /* HUGE_VAL, for a limit that is off */\n\n";
  o += "#define NLPID_NUM_CHANNELS 6\n#define NLPID_PARAMS_PER_CHANNEL 12\n\n";
  o += "/* Channel indices in nlpid_params[]. */\n";
  static const char* kCh[6] = {"X", "Y", "Z", "PHI", "THETA", "PSI"};
  for (int c = 0; c < 6; ++c) o += "#define NLPID_CH_" + std::string(kCh[c]) + " " + std::to_string(c) + "\n";
  o += "\n/* One parameter per line: NLPID_<channel>_<term>; 'free' marks a tuned value. */\n";
  for (const auto& p : e.parameters()) {
    o += "#define NLPID_" + Upper(p.channel()) + "_" + Upper(p.term()) + " (" + CNumber(p.value()) + ")";
    o += p.free() ? "  /* free */\n" : "  /* fixed */\n";
  }
  o += "\n/* The same values grouped by channel, in the order of the #defines. Define your table with\n";
  o += " *   static const nlpid_channel_params my_params[NLPID_NUM_CHANNELS] = NLPID_PARAMS_INITIALIZER;\n";
  o += " */\n";
  o += "typedef struct {\n  double k11, k12; /* proportional term: K_1 = k11 + k12 / (1 + exp(mu1 e^2)) */\n";
  o += "  double k21, k22; /* derivative term */\n  double k31, k32; /* integral term */\n";
  o += "  double alpha1, alpha2, alpha3; /* exponents of |e|, |de/dt|, |int e| */\n";
  o += "  double mu1, mu2, mu3; /* shaping of the nonlinear gain */\n} nlpid_channel_params;\n\n";
  o += "#define NLPID_PARAMS_INITIALIZER { \\\n";
  for (int c = 0; c < 6; ++c) {
    o += "  { /* " + std::string(quadsim::ChannelName(c)) + " */ ";
    for (int k = 0; k < 12; ++k) {
      o += (k ? ", " : "") + CNumber(e.parameters(c * 12 + k).value());
    }
    o += c < 5 ? " }, \\\n" : " } \\\n";
  }
  o += "}\n";
  // The options and model constants the parameters were scored with; a result from before they
  // were recorded gets the defaults, said so.
  const bool known = e.has_controller() && e.controller().integral_max_size() == 6 && e.controller().mass_kg() > 0;
  const tuner::v1::ExportedControllerOptions c = known ? e.controller() : ControllerOptionsOf(quadsim::Scenario{});
  o += known ? "\n/* Controller options and model constants of the scenario these values were scored on. */\n"
             : "\n/* Not recorded with these values: the defaults of docs/model.md, which the job's controller { }\n"
               " * and plant { } may have changed. */\n";
  o += "#define NLPID_MASS_KG (" + CNumber(c.mass_kg()) + ")\n";
  o += "#define NLPID_GRAVITY_M_S2 (" + CNumber(c.gravity_m_s2()) + ")\n";
  static const char* kAxis[3] = {"X", "Y", "Z"};
  for (int i = 0; i < 3 && i < c.inertia_kg_m2_size(); ++i) {
    o += "#define NLPID_I" + std::string(1, "XYZ"[i]) + std::string(1, "XYZ"[i]) + "_KG_M2 (" +
         CNumber(c.inertia_kg_m2(i)) + ")\n";
  }
  o += "#define NLPID_TILT_MAX_RAD (" + CNumber(c.tilt_max_rad()) + ")\n";
  for (int i = 0; i < c.integral_max_size() && i < 6; ++i) {
    o += "#define NLPID_INTEGRAL_MAX_" + std::string(kCh[i]) + " (" + CNumber(c.integral_max(i)) + ")\n";
  }
  o += "#define NLPID_CONTROL_PERIOD_S (" + CNumber(c.dt_s() * c.control_divider()) + ")\n";
  for (int i = 0; i < 3 && i < c.drag_per_mass_size(); ++i) {
    o += "#define NLPID_DRAG_PER_MASS_" + std::string(kAxis[i]) + " (" + CNumber(c.drag_per_mass(i)) + ")\n";
  }
  o += "/* D-term low-pass cut-off [Hz]; 0: none */\n";
  o += "#define NLPID_D_CUTOFF_HZ (" + CNumber(c.d_cutoff_hz()) + ")\n";
  o += "/* anti-windup: " + CommentSafe(c.anti_windup()) +
       " (clamp: |int e| <= integral_max; conditional: also no integration while saturated) */\n";
  o += "#define NLPID_ANTI_WINDUP " +
       std::string(c.anti_windup() == "conditional" ? "NLPID_ANTI_WINDUP_CONDITIONAL" : "NLPID_ANTI_WINDUP_CLAMP") + "\n";
  o += "/* feed-forward: " + CommentSafe(c.feedforward()) +
       " (reference: U = r'' + NLPID; model: also drag, tilt and yaw rate and acceleration) */\n";
  o += "#define NLPID_FEEDFORWARD " +
       std::string(c.feedforward() == "model" ? "NLPID_FEEDFORWARD_MODEL" : "NLPID_FEEDFORWARD_REFERENCE") + "\n";
  o += "\n/* The C port's configuration (deploy/controller-c/nlpid_cascade.h), every field in order:\n";
  o += " *   static const nlpid_cascade_config cfg = NLPID_CONFIG_INITIALIZER;\n";
  o += " * (the anti-windup and feed-forward names are that header's enumerators). */\n";
  o += "#define NLPID_CONFIG_INITIALIZER { \\\n";
  o += "  NLPID_MASS_KG, NLPID_GRAVITY_M_S2, {NLPID_IXX_KG_M2, NLPID_IYY_KG_M2, NLPID_IZZ_KG_M2}, \\\n";
  o += "  NLPID_TILT_MAX_RAD, \\\n";
  o += "  {NLPID_INTEGRAL_MAX_X, NLPID_INTEGRAL_MAX_Y, NLPID_INTEGRAL_MAX_Z, \\\n";
  o += "   NLPID_INTEGRAL_MAX_PHI, NLPID_INTEGRAL_MAX_THETA, NLPID_INTEGRAL_MAX_PSI}, \\\n";
  o += "  NLPID_CONTROL_PERIOD_S, NLPID_ANTI_WINDUP, NLPID_FEEDFORWARD, \\\n";
  o += "  {NLPID_DRAG_PER_MASS_X, NLPID_DRAG_PER_MASS_Y, NLPID_DRAG_PER_MASS_Z}, \\\n";
  o += "  NLPID_D_CUTOFF_HZ \\\n";
  o += "}\n";
  o += "\n#endif /* " + guard + " */\n";
  return o;
}

std::string RenderExport(const tuner::v1::ControllerExport& e, ExportFormat format) {
  switch (format) {
    case ExportFormat::kJson: return ExportJson(e) + "\n";
    case ExportFormat::kYaml: return ExportYaml(e);
    case ExportFormat::kCHeader: return ExportCHeader(e);
  }
  return "";
}

}  // namespace report
