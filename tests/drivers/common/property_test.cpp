// SPDX-License-Identifier: Apache-2.0
#include "drivers/common/property.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

namespace mvhsi::drivers {
namespace {

using ::testing::HasSubstr;

class PropertySetTest : public ::testing::Test {
 protected:
  void SetUp() override {
    set_.setOwner("ccd (sim)");
    set_.add(
        {.name = "exposure_s", .type = PropertyType::Double, .unit = "s", .min = 0.05, .max = 1.0},
        [this] { return PropertyValue(exposure_); },
        [this](const PropertyValue& v) {
          exposure_ = std::get<double>(v);
          return OkStatus();
        });
    set_.add(
        {.name = "mode", .type = PropertyType::String, .allowed_values = {"lctf", "ol490"}},
        [this] { return PropertyValue(mode_); },
        [this](const PropertyValue& v) {
          mode_ = std::get<std::string>(v);
          return OkStatus();
        });
    set_.add({.name = "serial", .type = PropertyType::String},
             [] { return PropertyValue(std::string("X1")); });
  }
  PropertySet set_;
  double exposure_ = 0.2;
  std::string mode_ = "lctf";
};

TEST_F(PropertySetTest, SetsValidValuesAndListsInRegistrationOrder) {
  ASSERT_TRUE(set_.set("exposure_s", 0.5).ok());
  EXPECT_DOUBLE_EQ(exposure_, 0.5);
  // An integer is accepted for a double property (a client typing "1").
  ASSERT_TRUE(set_.set("exposure_s", int64_t{1}).ok());
  EXPECT_DOUBLE_EQ(exposure_, 1.0);
  auto list = set_.list();
  ASSERT_EQ(list.size(), 3u);
  EXPECT_EQ(list[0].name, "exposure_s");
  EXPECT_EQ(list[2].name, "serial");
  EXPECT_TRUE(list[2].read_only);  // no setter → read-only
}

TEST_F(PropertySetTest, RejectsOutOfRangeWithLimitsAndUnitInMessage) {
  Status st = set_.set("exposure_s", 2.0);
  EXPECT_EQ(st.code(), absl::StatusCode::kOutOfRange);
  EXPECT_THAT(messageOf(st), HasSubstr("ccd (sim)"));
  EXPECT_THAT(messageOf(st), HasSubstr("[0.05, 1] s"));
  EXPECT_DOUBLE_EQ(exposure_, 0.2);  // the setter never saw the bad value
}

TEST_F(PropertySetTest, RejectsWrongTypeUnknownEnumReadOnlyAndUnknownName) {
  EXPECT_EQ(set_.set("exposure_s", std::string("fast")).code(), absl::StatusCode::kInvalidArgument);
  Status st = set_.set("mode", std::string("led"));
  EXPECT_EQ(st.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(messageOf(st), HasSubstr("lctf|ol490"));
  EXPECT_EQ(set_.set("serial", std::string("Y")).code(), absl::StatusCode::kFailedPrecondition);
  st = set_.set("exposure", 0.1);
  EXPECT_EQ(st.code(), absl::StatusCode::kNotFound);
  EXPECT_THAT(messageOf(st), HasSubstr("known: exposure_s, mode, serial"));
  EXPECT_EQ(set_.get("nope").status().code(), absl::StatusCode::kNotFound);
}

TEST_F(PropertySetTest, SetFromStringParsesByType) {
  ASSERT_TRUE(set_.setFromString("exposure_s", "0.25").ok());
  EXPECT_DOUBLE_EQ(exposure_, 0.25);
  ASSERT_TRUE(set_.setFromString("mode", "ol490").ok());
  EXPECT_EQ(mode_, "ol490");
  Status st = set_.setFromString("exposure_s", "0.2s");
  EXPECT_EQ(st.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(messageOf(st), HasSubstr("'0.2s' is not a number"));
  EXPECT_EQ(toString(*set_.get("exposure_s")), "0.25");
}

TEST(PropertyValueTest, ParsesBooleansAndIntegers) {
  EXPECT_EQ(std::get<bool>(*parsePropertyValue(PropertyType::Bool, "on")), true);
  EXPECT_EQ(std::get<int64_t>(*parsePropertyValue(PropertyType::Int, "-12")), -12);
  EXPECT_FALSE(parsePropertyValue(PropertyType::Int, "1.5").ok());
  EXPECT_FALSE(parsePropertyValue(PropertyType::Bool, "maybe").ok());
}

TEST_F(PropertySetTest, TrailingPropertiesStayLastWhateverIsAddedAfterThem) {
  PropertySet p;
  p.addTrailing({.name = "sim_fault", .type = PropertyType::String},
                [] { return PropertyValue(std::string()); });
  p.add({.name = "wavelength_nm"}, [] { return PropertyValue(550.0); });
  p.add({.name = "busy", .type = PropertyType::Bool}, [] { return PropertyValue(false); });
  std::vector<std::string> names;
  for (const auto& d : p.list()) names.push_back(d.name);
  EXPECT_EQ(names, (std::vector<std::string>{"wavelength_nm", "busy", "sim_fault"}));
}

TEST_F(PropertySetTest, CachedPropertiesReadWhatTheBackendPublishedAndBoundsLearnedAtOpenApply) {
  PropertySet p;
  p.setOwner("ccd (aravis)");
  p.addCached({.name = "sensor_temperature_c", .type = PropertyType::Double}, 20.0);
  EXPECT_DOUBLE_EQ(std::get<double>(*p.get("sensor_temperature_c")), 20.0);
  ASSERT_TRUE(p.update("sensor_temperature_c", -29.5).ok());
  EXPECT_DOUBLE_EQ(std::get<double>(*p.get("sensor_temperature_c")), -29.5);
  EXPECT_EQ(p.update("nope", 1.0).code(), absl::StatusCode::kNotFound);
  EXPECT_EQ(set_.update("exposure_s", 0.3).code(), absl::StatusCode::kInvalidArgument);  // not cached

  ASSERT_TRUE(set_.setLimits("exposure_s", 0.01, 2.0).ok());
  EXPECT_TRUE(set_.set("exposure_s", 1.5).ok());
  EXPECT_EQ(set_.set("exposure_s", 3.0).code(), absl::StatusCode::kOutOfRange);
  ASSERT_TRUE(set_.setAllowedValues("mode", {"lctf"}).ok());
  EXPECT_EQ(set_.set("mode", std::string("ol490")).code(), absl::StatusCode::kInvalidArgument);
}

TEST_F(PropertySetTest, AGetterMayFailAndMayReadTheSetItBelongsTo) {
  PropertySet p;
  p.add({.name = "temperature_c"}, []() -> StatusOr<PropertyValue> {
    return absl::UnavailableError("ccd (aravis): camera not answering");
  });
  p.add({.name = "twice"}, [&p]() -> StatusOr<PropertyValue> {
    MVHSI_ASSIGN_OR_RETURN(PropertyValue v, p.get("base"));
    return PropertyValue(2 * std::get<double>(v));
  });
  p.addCached({.name = "base"}, 1.5);
  EXPECT_EQ(p.get("temperature_c").status().code(), absl::StatusCode::kUnavailable);
  EXPECT_DOUBLE_EQ(std::get<double>(*p.get("twice")), 3.0);
}

}  // namespace
}  // namespace mvhsi::drivers
