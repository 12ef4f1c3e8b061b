// Where the test binaries find the source tree and the build folder. The
// paths live in one generated file per build (not on every compile line) so
// that ccache shares test objects between checkouts.
#pragma once
extern const char* const omnidist_test_source_dir;
extern const char* const omnidist_test_binary_dir;
#define OMNIDIST_SOURCE_DIR omnidist_test_source_dir
#define OMNIDIST_BINARY_DIR omnidist_test_binary_dir
