#include "checkpoint/checkpoint.h"

#include <stdexcept>

#include "store.pb.h"

namespace checkpoint {

namespace {

void PutRows(const std::vector<optim::Vector>& rows, google::protobuf::RepeatedField<double>* out) {
  for (const auto& r : rows) out->Add(r.begin(), r.end());
}

std::vector<optim::Vector> GetRows(const google::protobuf::RepeatedField<double>& in, size_t dim) {
  std::vector<optim::Vector> rows;
  if (dim == 0) return rows;
  if (in.size() % dim != 0) throw std::invalid_argument("saved optimiser state has a ragged matrix");
  for (int i = 0; i < in.size(); i += static_cast<int>(dim)) rows.emplace_back(in.begin() + i, in.begin() + i + dim);
  return rows;
}

void PutMembers(const std::vector<optim::Member>& ms, google::protobuf::RepeatedField<double>* x,
                google::protobuf::RepeatedField<double>* f, google::protobuf::RepeatedField<double>* v) {
  for (const auto& m : ms) {
    x->Add(m.x.begin(), m.x.end());
    f->Add(m.eval.f);
    // A failed evaluation is stored as violation -1 (a real violation is never negative).
    v->Add(m.eval.status == optim::EvalStatus::kFailed ? -1.0 : m.eval.violation);
  }
}

std::vector<optim::Member> GetMembers(const google::protobuf::RepeatedField<double>& x,
                                      const google::protobuf::RepeatedField<double>& f,
                                      const google::protobuf::RepeatedField<double>& v, size_t dim) {
  std::vector<optim::Member> out;
  const auto rows = GetRows(x, dim);
  if (rows.size() != static_cast<size_t>(f.size()) || rows.size() != static_cast<size_t>(v.size())) {
    throw std::invalid_argument("saved optimiser state has mismatched member arrays");
  }
  for (size_t i = 0; i < rows.size(); ++i) {
    optim::Member m;
    m.x = rows[i];
    m.eval.f = f[static_cast<int>(i)];
    const double viol = v[static_cast<int>(i)];
    if (viol < 0) {
      m.eval.status = optim::EvalStatus::kFailed;
    } else {
      m.eval.violation = viol;
      m.eval.status = viol > 0 ? optim::EvalStatus::kInfeasible : optim::EvalStatus::kOk;
    }
    out.push_back(std::move(m));
  }
  return out;
}

}  // namespace

std::string EncodeState(const optim::OptimizerState& s) {
  tuner::v1::OptimizerState pb;
  const size_t dim = s.box.lower.size();
  pb.set_dim(static_cast<uint32_t>(dim));
  pb.set_population(static_cast<uint32_t>(s.positions.size()));
  pb.set_generation(static_cast<uint32_t>(s.generation));
  pb.set_evaluations(s.evaluations);
  pb.set_rng(s.rng);
  PutRows(s.positions, pb.mutable_positions());
  PutRows(s.velocities, pb.mutable_velocities());
  PutMembers(s.pbest, pb.mutable_pbest_x(), pb.mutable_pbest_f(), pb.mutable_pbest_v());
  PutMembers(s.leaders, pb.mutable_leader_x(), pb.mutable_leader_f(), pb.mutable_leader_v());
  pb.set_num_leaders(static_cast<uint32_t>(s.leaders.size()));
  pb.mutable_box_lower()->Add(s.box.lower.begin(), s.box.lower.end());
  pb.mutable_box_upper()->Add(s.box.upper.begin(), s.box.upper.end());
  pb.set_last_improvement_generation(static_cast<uint32_t>(s.last_improvement_generation));
  pb.set_awaiting_results(s.awaiting_results);
  for (const auto& [name, values] : s.arrays) {  // a std::map: in name order, so the bytes are canonical
    tuner::v1::NamedArray* a = pb.add_arrays();
    a->set_name(name);
    a->mutable_values()->Add(values.begin(), values.end());
  }
  return pb.SerializeAsString();
}

optim::OptimizerState DecodeState(const std::string& bytes) {
  tuner::v1::OptimizerState pb;
  if (!pb.ParseFromString(bytes)) throw std::invalid_argument("saved optimiser state cannot be parsed");
  optim::OptimizerState s;
  const size_t dim = pb.dim();
  s.generation = static_cast<int>(pb.generation());
  s.evaluations = pb.evaluations();
  s.rng = pb.rng();
  s.positions = GetRows(pb.positions(), dim);
  s.velocities = GetRows(pb.velocities(), dim);
  s.pbest = GetMembers(pb.pbest_x(), pb.pbest_f(), pb.pbest_v(), dim);
  s.leaders = GetMembers(pb.leader_x(), pb.leader_f(), pb.leader_v(), dim);
  s.box.lower.assign(pb.box_lower().begin(), pb.box_lower().end());
  s.box.upper.assign(pb.box_upper().begin(), pb.box_upper().end());
  s.last_improvement_generation = static_cast<int>(pb.last_improvement_generation());
  s.awaiting_results = pb.awaiting_results();
  for (const tuner::v1::NamedArray& a : pb.arrays()) {
    if (!s.arrays.emplace(a.name(), optim::Vector(a.values().begin(), a.values().end())).second) {
      throw std::invalid_argument("saved optimiser state has the array '" + a.name() + "' twice");
    }
  }
  return s;
}

}  // namespace checkpoint
