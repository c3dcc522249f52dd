// The small configuration the nn tests build each model kind from: 3 inputs, 2 outputs, a
// window of 2 + 1 + 2 samples, one recurrent layer of 4 units (lstm: layers of 4 and 3 units
// and a dense hidden layer of 5), seed 21.
#ifndef DYNID_TESTS_NN_TEST_CONFIG_H_
#define DYNID_TESTS_NN_TEST_CONFIG_H_

#include <string>
#include <vector>

#include "dynid/nn/model.h"

namespace dynid::nn::testing_util {

inline ModelConfig Config(const std::string& kind) {
  ModelConfig c;
  c.kind = StringToModelKind(kind);
  c.num_inputs = 3;
  c.num_outputs = 2;
  c.past = 2;
  c.future = 2;
  c.units = kind == "lstm" ? std::vector<int>{4, 3} : std::vector<int>{4};
  c.hidden = kind == "lstm" ? std::vector<int>{5} : std::vector<int>{};
  c.seed = 21;
  return c;
}

}  // namespace dynid::nn::testing_util

#endif  // DYNID_TESTS_NN_TEST_CONFIG_H_
