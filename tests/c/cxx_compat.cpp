// The header compiles as C++ (extern "C", no C-only constructs) and links.
#include <cstdio>
#include <cstring>
#include <memory>

#include "urvm.h"

namespace {
struct ModelDeleter {
  void operator()(UrvmModel *m) const { urvm_model_free(m); }
};
using ModelPtr = std::unique_ptr<UrvmModel, ModelDeleter>;
}  // namespace

int main() {
  UrvmModelParams params{};
  params.struct_size = sizeof params;
  if (urvm_model_params_default(&params) != URVM_STATUS_OK) return 1;
  UrvmModel *raw = nullptr;
  if (urvm_model_create(&params, &raw) != URVM_STATUS_OK) return 1;
  ModelPtr model(raw);
  double q[6], pose[3];
  UrvmStatus s = urvm_model_initial_state(model.get(), q, 6);
  s = s == URVM_STATUS_OK ? urvm_forward_kinematics(model.get(), q, 6, pose, 3) : s;
  if (s != URVM_STATUS_OK) {
    std::fprintf(stderr, "%s: %s\n", urvm_status_name(s), urvm_last_error_message());
    return 1;
  }
  // UrvmStatus_ALL compiles in C++ and names every status in value order.
  static const UrvmStatus all[] = UrvmStatus_ALL;
  for (size_t i = 0; i < sizeof all / sizeof all[0]; i++)
    if (static_cast<size_t>(all[i]) != i || std::strcmp(urvm_status_name(all[i]), "URVM_STATUS_UNKNOWN") == 0)
      return 1;
  if (sizeof all / sizeof all[0] != 11) return 1;
  UrvmScheme scheme = URVM_SCHEME_DEXTEROUS;
  const char *name = nullptr;
  if (urvm_scheme_name(scheme, &name) != URVM_STATUS_OK || std::strcmp(name, "dexterous") != 0)
    return 1;
  std::printf("C++: urvm %s, end-effector at (%.4f, %.4f)\n", urvm_version(), pose[0], pose[1]);
  return std::strcmp(urvm_version(), URVM_VERSION_STRING) == 0 ? 0 : 1;
}
