#include "quadsim/tuning_space.h"

#include <cmath>
#include <sstream>
#include <stdexcept>

namespace quadsim {
namespace {

const char* kChannelNames[kNumChannels] = {"x", "y", "z", "phi", "theta", "psi"};
const char* kSlotNames[kParamsPerChannel] = {"K11", "K12", "K21", "K22", "K31", "K32",
                                             "alpha1", "alpha2", "alpha3", "mu1", "mu2", "mu3"};

bool IsAlpha(int index) {
  const int slot = index % kParamsPerChannel;
  return slot >= 6 && slot < 9;
}
bool IsMu(int index) { return index % kParamsPerChannel >= 9; }

void CheckIndex(int index) {
  if (index < 0 || index >= kNumParams) {
    throw std::invalid_argument("parameter index " + std::to_string(index) +
                                " is outside 0..71");
  }
}

}  // namespace

const char* ChannelName(int channel) { return kChannelNames[channel]; }

std::string ParamName(int index) {
  CheckIndex(index);
  return std::string(kChannelNames[index / kParamsPerChannel]) + "." +
         kSlotNames[index % kParamsPerChannel];
}

int ParamIndex(const std::string& name) {
  for (int i = 0; i < kNumParams; ++i) {
    if (ParamName(i) == name) return i;
  }
  return -1;
}

TuningSpace TuningSpace::Preset(const std::string& name) {
  TuningSpace s;
  s.preset_ = name;
  for (int i = 0; i < kNumParams; ++i) {
    ParamSpec& p = s.spec_[i];
    if (IsAlpha(i)) {
      p = ParamSpec{0.5, 1.5, false, 1.0};
    } else if (IsMu(i)) {
      p = ParamSpec{0.0, 10.0, false, 1.0};
    } else {
      p = ParamSpec{0.0, 10.0, false, 0.0};
    }
  }
  if (name == "nlpid-full") {
    // every parameter free
  } else if (name == "nlpid-gains") {
    for (int i = 0; i < kNumParams; ++i) {
      if (IsAlpha(i) || IsMu(i)) s.spec_[i].fixed = true;  // alpha = 1, mu = 1
    }
  } else if (name == "pid") {
    for (int c = 0; c < kNumChannels; ++c) {
      for (int j = 0; j < 3; ++j) {
        s.spec_[IndexK2(c, j)].fixed = true;  // K_j2 = 0: a linear PID
        s.spec_[IndexAlpha(c, j)].fixed = true;
        s.spec_[IndexMu(c, j)].fixed = true;
      }
    }
  } else {
    throw std::invalid_argument("tuning preset '" + name +
                                "' is unknown; expected one of nlpid-gains, nlpid-full, pid");
  }
  s.Rebuild();
  return s;
}

std::vector<std::string> TuningSpace::PresetNames() { return {"nlpid-gains", "nlpid-full", "pid"}; }

void TuningSpace::SetBounds(int index, double lower, double upper) {
  CheckIndex(index);
  spec_[index].lower = lower;
  spec_[index].upper = upper;
}

void TuningSpace::Fix(int index, double value) {
  CheckIndex(index);
  spec_[index].fixed = true;
  spec_[index].value = value;
  Rebuild();
}

void TuningSpace::Free(int index) {
  CheckIndex(index);
  spec_[index].fixed = false;
  Rebuild();
}

void TuningSpace::Rebuild() {
  free_.clear();
  for (int i = 0; i < kNumParams; ++i) {
    if (!spec_[i].fixed) free_.push_back(i);
  }
}

void TuningSpace::Validate() const {
  for (int i = 0; i < kNumParams; ++i) {
    const ParamSpec& p = spec_[i];
    std::ostringstream os;
    if (p.fixed) {
      if (!std::isfinite(p.value)) {
        os << "parameter " << ParamName(i) << " is fixed at a non-finite value " << p.value;
      } else if (IsAlpha(i) && !(p.value > 0)) {
        os << "parameter " << ParamName(i) << " (an exponent) must be positive, got " << p.value;
      }
    } else {
      if (!std::isfinite(p.lower) || !std::isfinite(p.upper)) {
        os << "parameter " << ParamName(i) << " has a non-finite bound [" << p.lower << ", "
           << p.upper << "]";
      } else if (p.lower > p.upper) {
        os << "parameter " << ParamName(i) << " has lower bound " << p.lower
           << " above upper bound " << p.upper;
      } else if (IsAlpha(i) && !(p.lower > 0)) {
        os << "parameter " << ParamName(i) << " (an exponent) needs a positive lower bound, got "
           << p.lower;
      }
    }
    if (!os.str().empty()) throw std::invalid_argument(os.str());
  }
}

std::vector<double> TuningSpace::FreeLower() const {
  std::vector<double> v;
  for (int i : free_) v.push_back(spec_[i].lower);
  return v;
}

std::vector<double> TuningSpace::FreeUpper() const {
  std::vector<double> v;
  for (int i : free_) v.push_back(spec_[i].upper);
  return v;
}

std::vector<std::string> TuningSpace::FreeNames() const {
  std::vector<std::string> v;
  for (int i : free_) v.push_back(ParamName(i));
  return v;
}

std::array<double, kNumParams> TuningSpace::Expand(const std::vector<double>& free) const {
  if (free.size() != free_.size()) {
    throw std::invalid_argument("parameter vector has " + std::to_string(free.size()) +
                                " values; tuning space '" + preset_ + "' has " +
                                std::to_string(free_.size()) + " free parameters");
  }
  std::array<double, kNumParams> full;
  for (int i = 0; i < kNumParams; ++i) full[i] = spec_[i].value;
  for (size_t k = 0; k < free_.size(); ++k) {
    if (!std::isfinite(free[k])) {
      std::ostringstream os;
      os << "parameter " << ParamName(free_[k]) << " (position " << k << ") is " << free[k];
      throw std::invalid_argument(os.str());
    }
    full[free_[k]] = free[k];
  }
  return full;
}

std::vector<double> TuningSpace::Contract(const std::array<double, kNumParams>& full) const {
  std::vector<double> v;
  for (int i : free_) v.push_back(full[i]);
  return v;
}

std::array<double, kNumParams> ParseParameterVector(const TuningSpace& space,
                                                    const std::vector<double>& values) {
  if (values.size() == static_cast<size_t>(kNumParams)) {
    std::array<double, kNumParams> full;
    for (int i = 0; i < kNumParams; ++i) {
      if (!std::isfinite(values[i])) {
        std::ostringstream os;
        os << "parameter " << ParamName(i) << " (position " << i << ") is " << values[i];
        throw std::invalid_argument(os.str());
      }
      full[i] = values[i];
    }
    return full;
  }
  if (values.size() != static_cast<size_t>(space.NumFree())) {
    throw std::invalid_argument("parameter vector has " + std::to_string(values.size()) +
                                " values; expected " + std::to_string(space.NumFree()) +
                                " (the free parameters of '" + space.preset() + "') or 72");
  }
  return space.Expand(values);
}

}  // namespace quadsim
