// A named sample: the values of one metric for one group (a model, a configuration, ...) over
// repeated runs. The unit of the group comparisons (summary, ANOVA, Tukey, letters).
#ifndef DYNID_STATS_GROUP_H_
#define DYNID_STATS_GROUP_H_

#include <string>
#include <vector>

namespace dynid::stats {

struct Group {
  std::string name;
  std::vector<double> values;
};

}  // namespace dynid::stats

#endif  // DYNID_STATS_GROUP_H_
