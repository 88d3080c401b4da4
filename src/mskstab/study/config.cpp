#include "mskstab/study/config.hpp"

namespace mskstab::study {

void Config::validate() const {
  setup.validate();
  analysis.validate();
  design.validate();
  force.validate();
  basin.validate();
}

}  // namespace mskstab::study
