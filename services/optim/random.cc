#include "optim/random.h"

#include <locale>
#include <sstream>

namespace optim {

namespace {

constexpr int kShift = 156;  // the middle word, m
constexpr uint64_t kMatrix = 0xb5026f5aa96619e9ULL;
constexpr uint64_t kUpper = 0xffffffff80000000ULL, kLower = 0x7fffffffULL;

uint64_t Mix(uint64_t w, uint64_t next, uint64_t far) {
  const uint64_t y = (w & kUpper) | (next & kLower);
  return far ^ (y >> 1) ^ ((0 - (y & 1)) & kMatrix);  // the multiplication by A without a branch
}

}  // namespace

Mt19937_64::Mt19937_64(uint64_t seed) {
  words_[0] = seed;
  for (int i = 1; i < kWords; ++i) {
    words_[i] = 6364136223846793005ULL * (words_[i - 1] ^ (words_[i - 1] >> 62)) + static_cast<uint64_t>(i);
  }
}

void Mt19937_64::Twist() {
  uint64_t* x = words_.data();
  // Three runs in which no word depends on one written in the same run, which is what lets the
  // compiler use vector registers.
  for (int i = 0; i < kWords - kShift; ++i) x[i] = Mix(x[i], x[i + 1], x[i + kShift]);
  for (int i = kWords - kShift; i < kWords - 1; ++i) x[i] = Mix(x[i], x[i + 1], x[i + kShift - kWords]);
  x[kWords - 1] = Mix(x[kWords - 1], x[0], x[kShift - 1]);
  Temper();
  next_ = 0;
}

void Mt19937_64::Temper() {
  for (int i = 0; i < kWords; ++i) {
    uint64_t z = words_[i];
    z ^= (z >> 29) & 0x5555555555555555ULL;
    z ^= (z << 17) & 0x71d67fffeda60000ULL;
    z ^= (z << 37) & 0xfff7eee000000000ULL;
    z ^= z >> 43;
    tempered_[i] = z;
  }
}

std::string Mt19937_64::Text() const {
  std::ostringstream os;
  os.imbue(std::locale::classic());
  for (uint64_t w : words_) os << w << ' ';
  os << next_;
  return os.str();
}

bool Mt19937_64::Read(const std::string& text) {
  std::istringstream is(text);
  is.imbue(std::locale::classic());
  std::array<uint64_t, kWords> words;
  int next = 0;
  for (uint64_t& w : words) is >> w;
  is >> next;
  if (is.fail() || next < 0 || next > kWords) return false;
  words_ = words;
  next_ = next;
  Temper();  // the words are the state after the last twist: their tempered values are the draws
  return true;
}

}  // namespace optim
