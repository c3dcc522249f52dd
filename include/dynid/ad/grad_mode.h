// Whether ops record gradients on the current thread (training) or not (inference).
#ifndef DYNID_AD_GRAD_MODE_H_
#define DYNID_AD_GRAD_MODE_H_

namespace dynid::ad {

// Gradient recording on/off for the current thread (on by default). Use NoGradGuard.
bool GradModeEnabled();
void SetGradModeEnabled(bool enabled);

// RAII: while alive, ops on this thread record nothing (inference mode); values are still
// computed into the tape's arena, which Reset() recycles.
class NoGradGuard {
 public:
  NoGradGuard() : previous_(GradModeEnabled()) { SetGradModeEnabled(false); }
  ~NoGradGuard() { SetGradModeEnabled(previous_); }
  NoGradGuard(const NoGradGuard&) = delete;
  NoGradGuard& operator=(const NoGradGuard&) = delete;

 private:
  bool previous_;
};

}  // namespace dynid::ad

#endif  // DYNID_AD_GRAD_MODE_H_
