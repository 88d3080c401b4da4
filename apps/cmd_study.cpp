#include "common.hpp"
namespace mskstab::app {
void add_study(CLI::App&) {}
}
