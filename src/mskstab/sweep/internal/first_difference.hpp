#pragma once
// Where two run identities differ, for the messages of agree() and of a checkpoint's resume.
#include <string>

namespace mskstab::sweep::internal {

// The first line where two identities (a command and its TOML) differ, with the TOML table it is
// in: "in [controller], <a_has> 'delay = 0.3', <b_has> 'delay = 0.2'"; "none" when they are equal.
std::string first_difference(const std::string& a, const std::string& b, const std::string& a_has,
                             const std::string& b_has);

}  // namespace mskstab::sweep::internal
