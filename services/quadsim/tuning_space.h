// The controller's 72 parameters (spec §8) and the subset a job tunes.
//
// Layout, channel-major over (x, y, z, phi, theta, psi); within a channel:
//   K11 K12 K21 K22 K31 K32 alpha1 alpha2 alpha3 mu1 mu2 mu3
// where term j = 1 acts on e, j = 2 on e-dot and j = 3 on the integral of e (eq. 27).
#pragma once

#include <array>
#include <string>
#include <vector>

namespace quadsim {

inline constexpr int kNumChannels = 6;
inline constexpr int kParamsPerChannel = 12;
inline constexpr int kNumParams = kNumChannels * kParamsPerChannel;

enum Channel { kChX = 0, kChY, kChZ, kChPhi, kChTheta, kChPsi };
const char* ChannelName(int channel);

// Index of a parameter in the full vector. term in {0, 1, 2} (P, D, I).
inline constexpr int IndexK1(int channel, int term) { return channel * 12 + 2 * term; }
inline constexpr int IndexK2(int channel, int term) { return channel * 12 + 2 * term + 1; }
inline constexpr int IndexAlpha(int channel, int term) { return channel * 12 + 6 + term; }
inline constexpr int IndexMu(int channel, int term) { return channel * 12 + 9 + term; }

// "x.K11", "phi.alpha2", ...; ParamIndex is the inverse (-1 when the name is unknown).
std::string ParamName(int index);
int ParamIndex(const std::string& name);

struct ParamSpec {
  double lower = 0;
  double upper = 10;
  bool fixed = false;
  double value = 0;  // the value used while the parameter is fixed
};

class TuningSpace {
 public:
  // "nlpid-gains" (36 K's free, alpha = mu = 1; the default), "nlpid-full" (72 free), "pid" (18
  // free: K_j1 only, K_j2 = 0, alpha = 1). Bounds are Table 6's: K in [0, 10], alpha in
  // [0.5, 1.5], mu in [0, 10]. Throws std::invalid_argument for an unknown name.
  static TuningSpace Preset(const std::string& name);
  static std::vector<std::string> PresetNames();

  // Overrides applied by a job.
  void SetBounds(int index, double lower, double upper);
  void Fix(int index, double value);
  void Free(int index);

  // Throws std::invalid_argument naming the parameter when a bound is NaN, lower > upper, or a
  // fixed value is outside what the controller accepts.
  void Validate() const;

  int NumFree() const { return static_cast<int>(free_.size()); }
  const std::vector<int>& FreeIndices() const { return free_; }
  const ParamSpec& Spec(int index) const { return spec_[index]; }
  std::vector<double> FreeLower() const;
  std::vector<double> FreeUpper() const;
  std::vector<std::string> FreeNames() const;

  // Free vector -> full 72-vector (fixed values filled in). Throws on a wrong length or a
  // non-finite entry, naming the position.
  std::array<double, kNumParams> Expand(const std::vector<double>& free) const;
  std::vector<double> Contract(const std::array<double, kNumParams>& full) const;

  const std::string& preset() const { return preset_; }

 private:
  void Rebuild();
  std::string preset_;
  std::array<ParamSpec, kNumParams> spec_{};
  std::vector<int> free_;
};

// Parses a parameter vector given either as the free vector of `space` or as all 72 values.
std::array<double, kNumParams> ParseParameterVector(const TuningSpace& space,
                                                    const std::vector<double>& values);

}  // namespace quadsim
