// The [model] kind = "chain" section that `dynid identify` and `dynid excite` share: one
// loader behind both configuration readers (io::Config for identify, excite's strict TOML
// reader), so the keys, their checks and their errors are the same in both.
#ifndef DYNID_SRC_IDENT_CHAIN_MODEL_SECTION_INTERNAL_H_
#define DYNID_SRC_IDENT_CHAIN_MODEL_SECTION_INTERNAL_H_

#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "dynid/ident/chain_identification.h"

namespace dynid::ident::internal {

// The reads the loader makes of a configuration, each recording the key as used.
class ModelKeys {
 public:
  virtual ~ModelKeys() = default;
  virtual const std::string& source() const = 0;  // the configuration file, for errors
  virtual bool Has(const std::string& key) const = 0;
  virtual std::string String(const std::string& key) = 0;  // called only when Has(key)
  virtual bool Bool(const std::string& key, bool fallback) = 0;
  virtual std::vector<std::string> Strings(const std::string& key) = 0;  // absent: empty
  // ${NAME} expanded; a relative path resolved as the reader resolves its paths. Called only
  // when Has(key).
  virtual std::filesystem::path Path(const std::string& key) = 0;
};

struct ChainModelSection {
  std::string urdf;  // model.urdf, resolved and lexically normal
  std::shared_ptr<const ChainModel> chain;
};

// Reads model.urdf, base, tip (required), coulomb, viscous (default true), offset (default
// `default_offset`: each command documents its own) and spring_joints (default none, each a
// joint of the chain), and builds the chain with its base parameters. Throws dynid::Error
// naming the file and key.
ChainModelSection LoadChainModelSection(ModelKeys* keys, bool default_offset);

}  // namespace dynid::ident::internal

#endif  // DYNID_SRC_IDENT_CHAIN_MODEL_SECTION_INTERNAL_H_
