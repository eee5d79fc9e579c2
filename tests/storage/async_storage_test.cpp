// Placeholder: tests come with the storage change under way.
#include <gtest/gtest.h>
