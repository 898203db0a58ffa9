// The motor-board protocol and firmware: golden frames of PROTOCOL.md checked by the shared parser and
// encoder, and the board's behaviour against the simulated drive train, in simulated time.
#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "core/model/speed_loop.h"
#include "firmware/board.h"
#include "firmware/host/sim_port.h"
#include "firmware/protocol.h"

namespace aumer {
namespace {

using protocol::Direction;
using protocol::FrameParser;
using protocol::ParseEvent;
using protocol::Reject;

std::vector<ParseEvent> parse_all(FrameParser& parser, const std::string& bytes) {
  std::vector<ParseEvent> events;
  for (char c : bytes) {
    const ParseEvent e = parser.feed(c);
    if (e.kind != ParseEvent::Kind::kNothing) events.push_back(e);
  }
  return events;
}

// Golden frames: the examples of PROTOCOL.md.
TEST(Protocol, EncodesTheDocumentedExamples) {
  char out[protocol::kMaxFrameBytes];
  EXPECT_EQ(std::string(out, protocol::encode_speed(out, 1000, -1000, false)), "<S03E8FC18>");
  EXPECT_EQ(std::string(out, protocol::encode_gains(out, 25, 1, false)), "<G1901>");
  EXPECT_EQ(std::string(out, protocol::encode_flag(out, 'E', true, false)), "<E1>");
  EXPECT_EQ(std::string(out, protocol::encode_identity(out, 1, 3, false)), "<I0103>");
  EXPECT_EQ(std::string(out, protocol::encode_battery(out, 12400, 'F', false)), "<V3070F>");
  EXPECT_EQ(std::string(out, protocol::encode_positions(out, 33536, -1, false)), "<P00008300FFFFFFFF>");
  EXPECT_EQ(std::string(out, protocol::encode_reject(out, 'E', Reject::kNotEnabled, false)), "<NE5>");
  // CRC-8 (poly 0x07, init 0): the standard check value of "123456789" is 0xF4 (CRC-8/SMBUS); "E1" by
  // hand, shifting MSB first: 0x45 → 0xDC, then 0xDC ^ 0x31 → 0x8D.
  EXPECT_EQ(protocol::crc8("123456789", 9), 0xF4);
  EXPECT_EQ(std::string(out, protocol::encode_flag(out, 'E', true, true)), "<E1*8D>");
}

TEST(Protocol, ParsesValidFramesInBothCases) {
  FrameParser parser(Direction::kHostToBoard);
  auto events = parse_all(parser, "<S03e8fc18>");
  ASSERT_EQ(events.size(), 1u);
  EXPECT_EQ(events[0].kind, ParseEvent::Kind::kFrame);
  EXPECT_EQ(parser.frame().s16(0), 1000);
  EXPECT_EQ(parser.frame().s16(4), -1000);
}

TEST(Protocol, ResynchronisesAndRejectsWhatIsNotAFrame) {
  FrameParser parser(Direction::kHostToBoard);
  // Noise outside frames is ignored; a '<' inside a frame restarts it.
  auto events = parse_all(parser, "xx\r\n<S03E8<E1>");
  ASSERT_EQ(events.size(), 1u);
  EXPECT_EQ(parser.frame().id, 'E');
  EXPECT_EQ(parser.discarded_partials(), 1u);
  struct Case {
    const char* bytes;
    char id;
    Reject reason;
  };
  for (const Case& c :
       {Case{"<S03E8>", 'S', Reject::kMalformed}, Case{"<SZZZZ0000>", 'S', Reject::kMalformed},
        Case{"<X12>", 'X', Reject::kUnknown}, Case{"<>", '?', Reject::kMalformed},
        Case{"<E1*00>", 'E', Reject::kCheckFailed}, Case{"<E1*D>", 'E', Reject::kMalformed},
        Case{"<S0000000000000000000000>", 'S', Reject::kMalformed}}) {
    events = parse_all(parser, c.bytes);
    ASSERT_EQ(events.size(), 1u) << c.bytes;
    EXPECT_EQ(events[0].kind, ParseEvent::Kind::kRejected) << c.bytes;
    EXPECT_EQ(events[0].id, c.id) << c.bytes;
    EXPECT_EQ(events[0].reason, c.reason) << c.bytes;
  }
  // With checks required, an unchecked frame is refused and a checked one accepted.
  parser.require_check(true);
  events = parse_all(parser, "<E1><E1*8D>");
  ASSERT_EQ(events.size(), 2u);
  EXPECT_EQ(events[0].reason, Reject::kCheckFailed);
  EXPECT_EQ(events[1].kind, ParseEvent::Kind::kFrame);
  EXPECT_TRUE(parser.frame().checked);
}

TEST(Protocol, HostParsesTelemetryFrames) {
  FrameParser parser(Direction::kBoardToHost);
  const auto events = parse_all(parser, "<S03E8FC18><P00008300FFFFFFFF><V2C24E><NE5><I0103>");
  ASSERT_EQ(events.size(), 5u);
  for (const auto& e : events)
    EXPECT_EQ(e.kind, ParseEvent::Kind::kFrame);
}

TEST(Protocol, HostRejectsLetterSlotsProtocolMdDoesNotAllow) {
  // Found by tools/fuzz (link target): a battery state 'Q' made a telemetry sample.
  FrameParser parser(Direction::kBoardToHost);
  const auto events = parse_all(parser, "<V3070Q><V3070f><N15><V3070L><N?1>");
  ASSERT_EQ(events.size(), 5u);
  EXPECT_EQ(events[0].kind, ParseEvent::Kind::kRejected);
  EXPECT_EQ(events[1].kind, ParseEvent::Kind::kRejected);
  EXPECT_EQ(events[2].kind, ParseEvent::Kind::kRejected);
  EXPECT_EQ(events[3].kind, ParseEvent::Kind::kFrame);
  EXPECT_EQ(events[4].kind, ParseEvent::Kind::kFrame);
}

TEST(BoardConfig, DefaultGainsAreTheDirectSynthesisDesign) {
  const auto design = model::to_firmware_gains(
      model::direct_synthesis_gains(model::derive({}), model::kDefaultLambdaS, model::kControlPeriodS), 12.0);
  const firmware::BoardConfig config;
  EXPECT_EQ(config.default_kc, design.kc);
  EXPECT_EQ(config.default_ki, design.ki);
  EXPECT_EQ(config.control_period_us, 65600u);
}

// The board in simulated time against the simulated drive train.
class BoardTest : public ::testing::Test {
 protected:
  firmware::SimulatedDriveTrainPort port_;
  firmware::BoardConfig config_;
  firmware::Board board_{config_, port_};
  std::uint64_t now_us_ = 1000;
  std::string received_;

  void send(const std::string& bytes) {
    for (char c : bytes)
      board_.receive(c, now_us_);
  }
  void run(double seconds) {
    for (int i = 0; i < int(seconds * 1000); ++i) {
      now_us_ += 1000;
      board_.service(now_us_);
      port_.step_physics(0.001);
      received_ += port_.take_transmit(1000);
    }
  }
  std::string take() { return std::exchange(received_, {}); }
};

TEST_F(BoardTest, IdentifiesAndRefusesBadFramesWithoutEffect) {
  send("<Q>");
  run(0.01);
  EXPECT_NE(take().find("<I0103>"), std::string::npos);
  send("<S03E803E8>");  // not enabled
  run(0.01);
  EXPECT_NE(take().find("<NS5>"), std::string::npos);
  send("<E1>");
  send("<S7FFF0000>");  // beyond 3.16 rad/s
  send("<W0001>");      // below 50 ms
  send("<R9999>");      // above 1000 ms
  send("<E7>");
  run(0.01);
  const std::string replies = take();
  for (const char* nak : {"<NS3>", "<NW3>", "<NR3>", "<NE3>"})
    EXPECT_NE(replies.find(nak), std::string::npos) << nak;
  EXPECT_EQ(board_.reference_mradps(0), 0);
  EXPECT_TRUE(board_.enabled());
}

TEST_F(BoardTest, SpeedLoopReachesOneRadianPerSecondAndEncodersCount) {
  send("<E1>");
  for (int i = 0; i < 20; ++i) {
    send("<S03E803E8>");
    run(0.1);
  }
  EXPECT_NEAR(board_.measured_mradps(0), 1000, 30);
  EXPECT_NEAR(port_.drive_train().left_speed_radps(), 1.0, 0.03);
  // 2 s at ~1 rad/s: about 1/π of a revolution's 33 536 counts per radian·2π.
  const std::int32_t counts = port_.encoder_counts(0);
  EXPECT_NEAR(counts, port_.drive_train().left_angle_rad() * 33536 / (2 * M_PI), 1.0);
  // Telemetry arrives in the order S, P, V.
  const std::string t = take();
  const auto s = t.rfind("<S"), p = t.rfind("<P"), v = t.rfind("<V");
  ASSERT_NE(v, std::string::npos);
  EXPECT_LT(s, p);
  EXPECT_LT(p, v);
}

TEST_F(BoardTest, WatchdogStopsTheWheelsWhenCommandsStop) {
  send("<E1><W00C8>");  // 200 ms
  for (int i = 0; i < 10; ++i) {
    send("<S03E803E8>");
    run(0.1);
  }
  EXPECT_GT(port_.drive_train().left_speed_radps(), 0.9);
  run(1.0);  // silence
  EXPECT_EQ(board_.reference_mradps(0), 0);
  EXPECT_NEAR(port_.drive_train().left_speed_radps(), 0.0, 0.02);
  EXPECT_EQ(board_.counters().watchdog_stops, 1u);
  EXPECT_TRUE(board_.enabled());  // braked, not disabled: a new <S> drives again
}

TEST_F(BoardTest, DisableCoastsAndCheckModeIsEnforced) {
  send("<E1><S03E803E8>");
  run(0.5);
  send("<E0>");
  run(0.05);
  EXPECT_FALSE(port_.drivers_enabled());
  EXPECT_EQ(board_.reference_mradps(0), 0);
  send("<K1>");
  take();
  send("<E1>");  // unchecked: refused
  run(0.1);
  const std::string replies = take();
  EXPECT_NE(replies.find("<NE4*"), std::string::npos) << replies;
  EXPECT_FALSE(board_.enabled());
  send("<E1*8D>");
  EXPECT_TRUE(board_.enabled());
  // Every frame the board sends now carries a check.
  run(0.2);
  const std::string telemetry = take();
  ASSERT_NE(telemetry.find("<S"), std::string::npos);
  protocol::FrameParser host(Direction::kBoardToHost);
  host.require_check(true);
  for (const auto& e : parse_all(host, telemetry))
    EXPECT_EQ(e.kind, ParseEvent::Kind::kFrame);
}

TEST_F(BoardTest, EmptyBatteryDisablesAndRefusesEnable) {
  send("<E1>");
  run(0.1);
  port_.battery().set_state_of_charge(0.0);  // open circuit 11.6 V, below 11.3 V under the 150 W load
  run(0.2);
  EXPECT_EQ(board_.battery_state(), 'E');
  EXPECT_FALSE(board_.enabled());
  take();
  send("<E1>");
  run(0.1);
  const std::string replies = take();
  EXPECT_NE(replies.find("<NE5>"), std::string::npos);
  EXPECT_NE(replies.find("E>"), std::string::npos);  // V frames report state E
}

}  // namespace
}  // namespace aumer
