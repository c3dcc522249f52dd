#include "dynid/rbd/data.h"

namespace dynid::rbd {

template struct DataTpl<double>;

}  // namespace dynid::rbd
