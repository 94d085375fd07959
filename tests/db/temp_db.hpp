// Helpers of the database tests: a fresh directory per test for database files (removed
// afterwards), a criterion row, and an independent look at a file through the plain SQLite API.
#pragma once

#include <sqlite3.h>
#include <unistd.h>

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>

#include <gtest/gtest.h>

#include "rig/db/results_db.hpp"

inline rig::db::CriterionRecord criterion(std::string metric, std::string cmp, std::optional<double> lo,
                                          std::optional<double> hi, double value, bool pass, bool marginal = false,
                                          std::string unit = "") {
  rig::db::CriterionRecord c;
  c.metric = std::move(metric);
  c.comparison = std::move(cmp);
  c.lower = lo;
  c.upper = hi;
  c.value = value;
  c.pass = pass;
  c.marginal = marginal;
  c.unit = std::move(unit);
  return c;
}

// The first column of the first row of `sql`, read-only; -1 when there is no row.
inline std::int64_t scalar(const std::string& path, const std::string& sql) {
  sqlite3* db = nullptr;
  EXPECT_EQ(sqlite3_open_v2(path.c_str(), &db, SQLITE_OPEN_READONLY, nullptr), SQLITE_OK);
  sqlite3_stmt* st = nullptr;
  EXPECT_EQ(sqlite3_prepare_v2(db, sql.c_str(), -1, &st, nullptr), SQLITE_OK) << sqlite3_errmsg(db);
  std::int64_t v = -1;
  if (sqlite3_step(st) == SQLITE_ROW) v = sqlite3_column_int64(st, 0);
  sqlite3_finalize(st);
  sqlite3_close(db);
  return v;
}

class TempDir {
 public:
  TempDir() {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    path_ = std::filesystem::temp_directory_path() /
            ("rig-db-" + std::to_string(::getpid()) + "-" + (info ? std::string(info->name()) : "x"));
    std::filesystem::remove_all(path_);
    std::filesystem::create_directories(path_);
  }
  ~TempDir() { std::filesystem::remove_all(path_); }
  std::string file(const std::string& name) const { return (path_ / name).string(); }

 private:
  std::filesystem::path path_;
};
