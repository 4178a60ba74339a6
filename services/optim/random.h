// The 64-bit Mersenne Twister (MT19937-64, Matsumoto and Nishimura 2000), the engine every
// optimiser draws from. It gives exactly the sequence of std::mt19937_64 for a seed, and its state
// text is the text that libstdc++'s std::mt19937_64 stream operators write and read (the 312
// words, then the position; libc++ writes another form), so stored checkpoints and the documented
// figures do not change with it.
//
// It exists because libstdc++'s engine tempers one word per call behind a branch and a call out
// of line: about 6 ns a draw here, which made the generator the largest cost of a DGWOA
// generation (population 50, 36 dimensions: 10,800 draws, about 67 us). This one twists and
// tempers all 312 words in two straight loops the compiler vectorises with the baseline
// instruction set (integer operations only, so the words are the same on every CPU), and a
// draw is a load: about 1.8 ns.
#pragma once

#include <array>
#include <cstdint>
#include <string>

namespace optim {

class Mt19937_64 {
 public:
  static constexpr int kWords = 312;

  explicit Mt19937_64(std::uint64_t seed = 5489u);

  std::uint64_t operator()() {
    if (next_ >= kWords) Twist();
    return tempered_[next_++];
  }

  // The state as libstdc++'s std::mt19937_64 operator<< writes it: the 312 words, then the
  // position, in the classic locale.
  std::string Text() const;
  // Reads Text()'s form (and so a std::mt19937_64's); false, with *this unchanged, if it is not
  // 312 words and a position of at most 312.
  bool Read(const std::string& text);

 private:
  void Twist();
  void Temper();

  std::array<std::uint64_t, kWords> words_{};
  std::array<std::uint64_t, kWords> tempered_{};
  int next_ = kWords;  // the next word to give; kWords: twist first
};

}  // namespace optim
