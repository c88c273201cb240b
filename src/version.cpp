// The version of the linked library (see pkmsens/version.hpp).
#include <pkmsens/version.hpp>

namespace pkmsens {

const char* version() noexcept { return PKMSENS_VERSION_STRING; }

}  // namespace pkmsens
