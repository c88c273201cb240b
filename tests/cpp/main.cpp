// Test runner entry point: Catch2 v2's (Debian's catch2 package); v3 links Catch2::Catch2WithMain.
#if !defined(PKMSENS_CATCH2_MAJOR) || PKMSENS_CATCH2_MAJOR < 3
#define CATCH_CONFIG_MAIN
#include <catch2/catch.hpp>
#endif
