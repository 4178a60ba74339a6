// What the firmware sees of the vehicle (ControllerOptions: delay_periods and the cut-offs): a
// measurement delay of whole control periods and first-order low-pass filters, lane-generic so the
// lockstep kernel and the scalar flight (FlyScalar) run the same arithmetic.
#pragma once

#include "quadsim/controller.h"
#include "quadsim/detmath.h"

namespace quadsim::impl {

// A first-order low-pass H(s) = 1 / (1 + s / (2 pi f_c)) discretised by the bilinear transform
// with the cut-off pre-warped, K = tan(pi f_c T): y_k = a (x_k + x_{k-1}) + b y_{k-1} with
// a = K / (1 + K), b = (1 - K) / (1 + K). Pre-warping puts the discrete filter's -3 dB point
// exactly at f_c (for f_c below Nyquist), and its gain at DC is 1. tan comes from the
// deterministic sin and cos, so every worker has the same coefficients.
struct LowPass {
  LowPass() = default;
  LowPass(double cutoff_hz, double period_s) {
    if (!(cutoff_hz > 0)) return;
    double s, c;
    detmath::SinCos(3.14159265358979323846 * cutoff_hz * period_s, &s, &c);
    const double k = s / c;
    on = true;
    a = k / (1.0 + k);
    b = (1.0 - k) / (1.0 + k);
  }
  bool on = false;
  double a = 1, b = 0;
  // One sample; `x_prev` and `y` are the filter's state (both start at the first sample).
  template <class T>
  QS_INLINE T Step(T x, T* x_prev, T* y) const {
    const T out = a * (x + *x_prev) + b * *y;
    *x_prev = x;
    *y = out;
    return out;
  }
};

// The measurement path of one simulation: delay, then the estimator's filter on position, velocity
// and attitude and the gyro's on the body rates. It starts filled with its first sample, as a
// vehicle at rest would have settled its estimator before take-off.
template <class T>
struct SensorChain {
  SensorChain(const ControllerOptions& co, double period_s)
      : delay(co.delay_periods < 0 ? 0 : co.delay_periods > kMaxDelayPeriods ? kMaxDelayPeriods : co.delay_periods),
        estimator(co.estimator_cutoff_hz, period_s),
        gyro(co.rate_cutoff_hz, period_s) {}  // the delay bounded to the ring (Validate refuses more)

  // `raw`: the 12 measured states (spec §1 layout) at this control update; `out`: what the
  // controller gets.
  QS_INLINE void Sample(const T* raw, T* out) {
    if (!primed) {
      for (int d = 0; d <= delay; ++d) {
        for (int i = 0; i < 12; ++i) ring[d][i] = raw[i];
      }
      for (int i = 0; i < 12; ++i) x_prev[i] = y[i] = raw[i];
      primed = true;
    }
    // Write this sample, then step to the oldest of the delay + 1 kept: the one `delay` updates ago.
    for (int i = 0; i < 12; ++i) ring[head][i] = raw[i];
    head = head == delay ? 0 : head + 1;
    const T* delayed = ring[head];
    for (int i = 0; i < 9; ++i) out[i] = estimator.on ? estimator.Step(delayed[i], &x_prev[i], &y[i]) : delayed[i];
    for (int i = 9; i < 12; ++i) out[i] = gyro.on ? gyro.Step(delayed[i], &x_prev[i], &y[i]) : delayed[i];
  }

  // Zeroes what the lanes outside `alive` hold, as the kernel parks a lane whose flight ended.
  template <class M>
  QS_INLINE void Park(M alive) {
    const T zero = detmath::Splat<T>(0.0);
    for (int d = 0; d <= delay; ++d) {
      for (int i = 0; i < 12; ++i) ring[d][i] = detmath::Select(alive, ring[d][i], zero);
    }
    for (int i = 0; i < 12; ++i) {
      x_prev[i] = detmath::Select(alive, x_prev[i], zero);
      y[i] = detmath::Select(alive, y[i], zero);
    }
  }

  int delay;
  LowPass estimator, gyro;
  bool primed = false;
  int head = 0;
  T ring[kMaxDelayPeriods + 1][12];
  T x_prev[12], y[12];
};

}  // namespace quadsim::impl
