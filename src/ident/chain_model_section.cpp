#include "ident/chain_model_section_internal.h"

#include <fmt/format.h>

#include <algorithm>
#include <utility>

#include "dynid/core/error.h"
#include "dynid/rbd/regressor.h"
#include "dynid/rbd/urdf.h"

namespace dynid::ident::internal {

ChainModelSection LoadChainModelSection(ModelKeys* keys, bool default_offset) {
  const std::string& source = keys->source();
  for (const char* key : {"model.urdf", "model.base", "model.tip"}) {
    if (!keys->Has(key)) {
      throw Error(fmt::format("{}: [model] kind = \"chain\" needs the key '{}'", source, key));
    }
  }
  ChainModelSection out;
  out.urdf = keys->Path("model.urdf").lexically_normal().string();
  const std::string base = keys->String("model.base");
  const std::string tip = keys->String("model.tip");
  rbd::RegressorOptions regressor;
  regressor.coulomb = keys->Bool("model.coulomb", true);
  regressor.viscous = keys->Bool("model.viscous", true);
  regressor.offset = keys->Bool("model.offset", default_offset);
  regressor.spring_joints = keys->Strings("model.spring_joints");
  rbd::Model model = rbd::LoadUrdfChain(out.urdf, base, tip);
  const std::vector<std::string> joints = model.JointNames();
  for (const std::string& spring : regressor.spring_joints) {
    if (std::find(joints.begin(), joints.end(), spring) == joints.end()) {
      std::string list;
      for (const std::string& j : joints) list += (list.empty() ? "" : ", ") + j;
      throw Error(fmt::format("{}: key 'model.spring_joints': no joint '{}' in the chain ({})",
                              source, spring, list));
    }
  }
  rbd::RegressorLayout layout(model, regressor);
  out.chain = std::make_shared<const ChainModel>(std::move(model), std::move(layout));
  return out;
}

}  // namespace dynid::ident::internal
