#include <catch2/catch.hpp>

#include <cmath>

#include "manitrack/data/dropout.hpp"
#include "manitrack/sdk/error.hpp"

using namespace manitrack;
using namespace manitrack::data;

namespace {
const std::vector<std::string> kSensors = {"left_forearm", "right_forearm", "left_shin"};
}

TEST_CASE("dropout lists parse into labelled scenarios", "[data][dropout]") {
  const auto d = parse_dropouts("cells:0.1,sensor:left_shin,sensor:left_forearm+right_forearm", kSensors, 7);
  REQUIRE(d.size() == 3);
  CHECK(d[0].label == "cells 10%");
  CHECK(d[0].cell_rate == 0.1);
  CHECK(d[0].seed == 7);
  CHECK(d[1].label == "no left_shin");
  CHECK(d[1].sensors == std::vector<std::string>{"left_shin"});
  CHECK(d[2].sensors.size() == 2);
  const auto each = parse_dropouts("sensor:each", kSensors);
  REQUIRE(each.size() == 3);
  CHECK(each[2].label == "no left_shin");
}

TEST_CASE("bad dropout items are refused with what was expected", "[data][dropout]") {
  CHECK_THROWS_WITH(parse_dropouts("cells:1.5", kSensors), Catch::Contains("'cells:1.5'") && Catch::Contains("(0, 1)"));
  CHECK_THROWS_WITH(parse_dropouts("cells:x", kSensors), Catch::Contains("(0, 1)"));
  CHECK_THROWS_WITH(parse_dropouts("sensor:head", kSensors), Catch::Contains("no sensor 'head'") &&
                                                                    Catch::Contains("left_forearm, right_forearm"));
  CHECK_THROWS_WITH(parse_dropouts("sensors:left_shin", kSensors), Catch::Contains("unknown kind"));
  CHECK_THROWS_WITH(parse_dropouts("cells", kSensors), Catch::Contains("expected cells:P"));
  CHECK_THROWS_WITH(parse_dropouts("sensor:left_shin,sensor:each", kSensors), Catch::Contains("twice"));
}

TEST_CASE("a sensor dropout empties exactly that sensor's columns", "[data][dropout]") {
  Eigen::MatrixXd s = Eigen::MatrixXd::Ones(50, 6);
  apply_dropout(s, parse_dropouts("sensor:right_forearm", kSensors)[0], kSensors, 2, 0);
  for (Eigen::Index c = 0; c < 6; ++c) {
    INFO("column " << c);
    CHECK(s.col(c).array().isNaN().all() == (c == 2 || c == 3));
    CHECK(s.col(c).array().isNaN().any() == (c == 2 || c == 3));
  }
  CHECK_THROWS_WITH(apply_dropout(s, parse_dropouts("sensor:left_shin", kSensors)[0], kSensors, 3, 0),
                    Catch::Contains("6 sensor columns"));
}

TEST_CASE("cell dropouts hit the rate, are seeded per sequence and keep missing cells missing", "[data][dropout]") {
  const Dropout d = parse_dropouts("cells:0.1", kSensors, 3)[0];
  Eigen::MatrixXd a = Eigen::MatrixXd::Ones(20000, 6), b = a, c = a;
  apply_dropout(a, d, kSensors, 2, 0);
  apply_dropout(b, d, kSensors, 2, 0);
  apply_dropout(c, d, kSensors, 2, 1);
  const double rate = a.array().isNaN().cast<double>().mean();
  CHECK(rate == Approx(0.1).margin(0.005));  // 120,000 cells: sd of the rate ~0.0009
  CHECK((a.array().isNaN() == b.array().isNaN()).all());      // same seed and sequence: same cells
  CHECK_FALSE((a.array().isNaN() == c.array().isNaN()).all());  // another sequence: other cells
  // Independent per column: every column near the rate.
  for (Eigen::Index col = 0; col < 6; ++col) CHECK(a.col(col).array().isNaN().cast<double>().mean() == Approx(0.1).margin(0.01));
  Eigen::MatrixXd e = Eigen::MatrixXd::Ones(100, 6);
  e(5, 1) = std::nan("");
  apply_dropout(e, d, kSensors, 2, 0);
  CHECK(std::isnan(e(5, 1)));
}
