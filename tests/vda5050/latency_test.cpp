// agv-sim's command latency (vda5050/latency.h): ISO 8601 timestamps as our
// HeaderStamper and JavaScript's toISOString() write them, and the
// nearest-rank percentiles of the summary line.
#include "fleetpick/vda5050/latency.h"

#include <gtest/gtest.h>

#include "fleetpick/vda5050/topics.h"

namespace fleetpick::vda5050 {
namespace {

using namespace std::chrono;

TEST(Latency, ParsesWhatHeaderStamperWrites) {
  const auto t = system_clock::time_point{milliseconds{1'797'322'836'123}};
  const std::string text = iso8601_utc(t);
  const auto back = parse_iso8601_utc(text);
  ASSERT_TRUE(back.has_value()) << text;
  EXPECT_EQ(duration_cast<milliseconds>(*back - t).count(), 0) << text;
}

TEST(Latency, ParsesFractionsAndOffsets) {
  const auto base = parse_iso8601_utc("2026-12-15T05:40:36Z");
  ASSERT_TRUE(base.has_value());
  EXPECT_EQ(
      duration_cast<microseconds>(*parse_iso8601_utc("2026-12-15T05:40:36.5Z") - *base).count(),
      500'000);
  EXPECT_EQ(duration_cast<microseconds>(*parse_iso8601_utc("2026-12-15T05:40:36.123456Z") - *base)
                .count(),
            123'456);
  // 06:40:36+01:00 is 05:40:36Z.
  EXPECT_EQ(*parse_iso8601_utc("2026-12-15T06:40:36+01:00"), *base);
  EXPECT_EQ(duration_cast<seconds>(*base - *parse_iso8601_utc("1970-01-01T00:00:00Z")).count(),
            1'797'313'236);
}

TEST(Latency, RefusesMalformedTimestamps) {
  for (const char* bad :
       {"", "2026-12-15", "2026-12-15T05:40:36", "2026-12-15 05:40:36Z", "2026-13-15T05:40:36Z",
        "2026-02-30T05:40:36Z", "2026-12-15T25:40:36Z", "2026-12-15T05:40:36.Z",
        "2026-12-15T05:40:36Zjunk", "2026-12-15T05:40:36+0100", "x026-12-15T05:40:36Z"}) {
    EXPECT_FALSE(parse_iso8601_utc(bad).has_value()) << bad;
  }
}

TEST(Latency, PercentilesAreNearestRank) {
  LatencySamples l;
  EXPECT_EQ(l.summary("command latency"), "command latency p50 0.0 ms p99 0.0 ms (n=0)");
  for (int i = 100; i >= 1; --i) l.add(microseconds{i * 1000});  // 1..100 ms
  EXPECT_DOUBLE_EQ(l.percentile_ms(0.5), 50.0);
  EXPECT_DOUBLE_EQ(l.percentile_ms(0.99), 99.0);
  EXPECT_DOUBLE_EQ(l.percentile_ms(1.0), 100.0);
  EXPECT_DOUBLE_EQ(l.percentile_ms(0.0), 1.0);
  EXPECT_EQ(l.summary("command latency"), "command latency p50 50.0 ms p99 99.0 ms (n=100)");
}

}  // namespace
}  // namespace fleetpick::vda5050
