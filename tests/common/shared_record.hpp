// The folder that $SHARED/ means when the tests load or list the shipped scenarios. The real ADIS
// record that scenarios/replay-static.toml replays lives in ../shared beside the checkout and,
// by its licence (CC BY-NC-SA), is never copied into it; a clone elsewhere has no ../shared.
// Loading and listing a scenario check only that its record is a readable regular file within
// the size cap (the samples are read when it runs), so where the record is absent a scratch
// folder with an empty file of its name stands in, and every assertion on the scenarios holds.
// The tests that read the record's samples skip where it is absent (tests/core/test_replay_static.cpp).
#pragma once

#include <filesystem>
#include <fstream>

namespace test_common {

inline constexpr const char* kSharedRecord = "data/adis16405-static-100hz.csv";

// `checkout_shared` is ../shared beside the checkout (RIG_SHARED_DIR); `scratch` a folder the
// test owns and removes.
inline std::filesystem::path shared_dir_for_loading(const std::filesystem::path& checkout_shared,
                                                    const std::filesystem::path& scratch) {
  if (std::filesystem::is_regular_file(checkout_shared / kSharedRecord)) return checkout_shared;
  const std::filesystem::path stand_in = scratch / "shared";
  std::filesystem::create_directories((stand_in / kSharedRecord).parent_path());
  std::ofstream(stand_in / kSharedRecord).flush();
  return stand_in;
}

}  // namespace test_common
