// The motor-board protocol and firmware: golden frames of PROTOCOL.md checked by the shared parser and
// encoder, and the board's behaviour against the simulated drive train, in simulated time.
#include <gtest/gtest.h>

#include <functional>

#include <cmath>
#include <string>
#include <utility>
#include <vector>

#include "core/model/speed_loop.h"
#include "firmware/board.h"
#include "firmware/encoder.h"
#include "firmware/host/sim_port.h"
#include "firmware/protocol.h"
#include "hal/protocol_link.h"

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

// Operator tryout: a port that echoes what it is sent read back the host's own <S…> frames as a board's, and
// the console showed "board up" and took Start with no telemetry at all. Only frames the host never sends
// make the link live.
TEST(Protocol, TheHostsOwnFramesReadBackAreNoAnswer) {
  for (const bool checked : {true, false}) {
    hal::ProtocolLink link;
    link.set_check_mode(checked);
    const std::string echoed = link.check_mode_frame(checked) + link.u16('W', 500) + link.gains(8, 5) +
                               link.flag('E', true) + link.identify() + link.speed(0, 0) +
                               link.speed(2613, 2615) + link.speed(-300, 300);
    link.receive(echoed.data(), echoed.size(), 1000);
    EXPECT_EQ(link.last_frame_us(), 0u) << "its own frames made the link live; checked " << checked;
    EXPECT_FALSE(link.latest().has_value());
    EXPECT_EQ(link.stats().frames_received, 3u) << "its <S> frames, parsed as frames of the board's form";
    // A board's telemetry set (board.cpp's send_telemetry): live.
    char out[protocol::kMaxFrameBytes];
    std::string telemetry(out, protocol::encode_speed(out, 1000, -1000, checked));
    telemetry.append(out, protocol::encode_positions(out, 33536, -1, checked));
    telemetry.append(out, protocol::encode_battery(out, 11300, 'L', checked));
    link.receive(telemetry.data(), telemetry.size(), 2000);
    EXPECT_EQ(link.last_frame_us(), 2000u) << "a board's telemetry set; checked " << checked;
    EXPECT_TRUE(link.latest().has_value());
  }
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

// Tryout: with Kc 255 the loop limit-cycles, and a robot told to stop kept rocking at ±0.4 rad/s, its heading
// creeping, for as long as the host kept sending zero. A stop parks the drive after the PI's braking time.
TEST_F(BoardTest, AStopParksTheDriveWhateverTheGains) {
  send("<E1><G" + std::string("FFFF") + ">");
  for (int i = 0; i < 10; ++i) {
    send("<S03E803E8>");
    run(0.1);
  }
  EXPECT_FALSE(board_.parked());
  double worst_after_park_radps = 0;
  for (int i = 0; i < 30; ++i) {  // the host keeps the link alive with zero references
    send("<S00000000>");
    run(0.1);
    if (i >= 10) {  // parked within 1 s of the stop
      EXPECT_TRUE(board_.parked()) << i;
      EXPECT_EQ(board_.duty(0), 0);
      EXPECT_EQ(board_.duty(1), 0);
    }
    if (i >= 15)  // and braked to rest half a second later
      worst_after_park_radps =
          std::max({worst_after_park_radps, std::abs(port_.drive_train().left_speed_radps()),
                    std::abs(port_.drive_train().right_speed_radps())});
  }
  EXPECT_LT(worst_after_park_radps, 0.02);
  EXPECT_EQ(board_.counters().watchdog_stops, 0u);
  // A new speed drives again, from a reset PI.
  send("<S03E803E8>");
  run(0.1);
  EXPECT_FALSE(board_.parked());
  EXPECT_GT(port_.drive_train().left_speed_radps(), 0.1);
}

// Operator tryout: Ki set to 0 while driving, and the console's Stop left the wheels turning at ~1.9 rad/s
// for as long as the host sent zero: the incremental PI returns its output to zero only through Ki·e, so the
// integral built up before stays in the duty. A stop that makes no progress parks: the wheels are at rest
// 1.5 s after it, whatever the gains.
TEST_F(BoardTest, AStopThatDoesNotSlowParksEvenWithoutIntegralAction) {
  for (const char* gains : {"0800", "0100", "0000", "FF00"}) {
    SCOPED_TRACE(gains);
    send("<E1><G0805>");  // driving on the default gains, which build the integral up
    for (int i = 0; i < 10; ++i) {
      send("<S03E803E8>");
      run(0.1);
    }
    send(std::string("<G") + gains + ">");  // then the gains change, still driving
    for (int i = 0; i < 10; ++i) {
      send("<S03E803E8>");
      run(0.1);
    }
    double worst_after_1_5_s = 0;
    for (int i = 0; i < 25; ++i) {  // the host keeps sending zero
      send("<S00000000>");
      run(0.1);
      if (i >= 14)
        worst_after_1_5_s = std::max({worst_after_1_5_s, std::abs(port_.drive_train().left_speed_radps()),
                                      std::abs(port_.drive_train().right_speed_radps())});
    }
    EXPECT_TRUE(board_.parked());
    EXPECT_EQ(board_.duty(0), 0);
    EXPECT_LT(worst_after_1_5_s, 0.02);
    EXPECT_EQ(board_.counters().watchdog_stops, 0u);
    send("<E0>");  // the next gains start from rest
    run(0.5);
  }
}

// Parking must not cut short the PI's own braking: with the default gains the wheels come to rest from the
// protocol's top speed, and if the drive parks at all it is at rest by then.
TEST_F(BoardTest, WithTheDefaultGainsTheStopIsThePisOwn) {
  send("<E1>");
  char top[protocol::kMaxFrameBytes];
  const std::string full(
      top, protocol::encode_speed(top, protocol::kMaxSpeedRefMradps, protocol::kMaxSpeedRefMradps, false));
  for (int i = 0; i < 20; ++i) {
    send(full);
    run(0.1);
  }
  ASSERT_GT(port_.drive_train().left_speed_radps(), 2.5);
  send("<S00000000>");
  double at_rest_s = -1;
  for (int ms = 1; ms <= 2000; ++ms) {
    if (ms % 100 == 0) send("<S00000000>");
    run(0.001);
    const double speed = std::abs(port_.drive_train().left_speed_radps());
    if (at_rest_s < 0 && speed < 0.02) at_rest_s = ms * 1e-3;
    if (board_.parked()) {
      EXPECT_LT(speed, 0.05) << "parked while still braking, at " << ms << " ms";
    }
  }
  EXPECT_GT(at_rest_s, 0.0);
  EXPECT_LT(at_rest_s, 0.75);
}

// CLI review: over the pty the wheels dropped from 1000 to ~245 mrad/s several times in 20 s with <S> every
// 20 ms. The host port stamps a tick's bytes with its end time, then runs the control periods the tick
// covered, so a command can be stamped after the period that sees it; the watchdog read that as ancient.
TEST_F(BoardTest, ACommandStampedAfterTheControlPeriodIsFreshNotExpired) {
  send("<E1><W0032>");  // the shortest watchdog, 50 ms
  for (int i = 0; i < 200; ++i) {
    for (char c : std::string("<S03E803E8>"))
      board_.receive(c, now_us_ + 4000);  // received at the end of a 4 ms tick...
    run(0.004);                           // ...whose periods run after it
  }
  EXPECT_EQ(board_.counters().watchdog_stops, 0u);
  EXPECT_NEAR(port_.drive_train().left_speed_radps(), 1.0, 0.03);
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
  // The host's <K> is always checked (hal::ProtocolLink::check_mode_frame), so a board left in check mode by
  // an earlier session takes a <K0> from a host configured without checks (tryout: an unchecked <K0> was
  // refused, and every command after it).
  send(hal::ProtocolLink().check_mode_frame(false));
  take();
  send("<E0>");  // unchecked again: taken
  EXPECT_FALSE(board_.enabled());
  send("<E1>");
  EXPECT_TRUE(board_.enabled());
  EXPECT_EQ(take().find("<N"), std::string::npos);
}

TEST_F(BoardTest, EmptyBatteryDisablesAndRefusesEnable) {
  send("<E1>");
  run(0.1);
  port_.battery().set_state_of_charge(0.0);  // open circuit 11.6 V, below 11.3 V under the 150 W load
  run(0.3);                                  // four control periods below 11.3 V
  EXPECT_EQ(board_.battery_state(), 'E');
  EXPECT_FALSE(board_.enabled());
  take();
  send("<E1>");
  run(0.1);
  const std::string replies = take();
  EXPECT_NE(replies.find("<NE5>"), std::string::npos);
  EXPECT_NE(replies.find("E>"), std::string::npos);  // V frames report state E
}

// A port whose wheels do not turn, whatever the drive does, so the speed loop sees no motion: blocked, the
// encoders creeping one count a read (the play of a blocked gear train), or, with `unplugged`, reading 0.
class FailedEncoderPort final : public firmware::BoardPort {
 public:
  std::int32_t encoder_counts(int wheel) override { return unplugged ? 0 : ++reads[wheel]; }
  bool unplugged = false;
  std::int32_t reads[2] = {0, 0};
  void set_drive(int wheel, std::int16_t d) override { duty[wheel] = d; }
  void enable_drivers(bool on) override { drivers_enabled = on; }
  std::uint16_t battery_millivolts() override { return battery_mv; }
  void uart_write(const char* data, std::size_t length) override { transmitted.append(data, length); }
  std::size_t uart_pending() override { return 0; }  // the test reads what was sent as if on the line at once

  std::int16_t duty[2] = {0, 0};
  bool drivers_enabled = false;
  std::uint16_t battery_mv = 12600;
  std::string transmitted;
};

class FailedEncoderBoardTest : public ::testing::Test {
 protected:
  FailedEncoderPort port_;
  firmware::BoardConfig config_;
  firmware::Board board_{config_, port_};
  std::uint64_t now_us_ = 1000;

  void send(const std::string& bytes) {
    for (char c : bytes)
      board_.receive(c, now_us_);
  }
  void run_ms(int ms) {
    for (int i = 0; i < ms; ++i) {
      now_us_ += 1000;
      board_.service(now_us_);
    }
  }
  // GIVEN an enabled board driven at +1 rad/s, renewed every 100 ms until the PI, seeing no motion, saturates
  // its output (0.8 s; a second later the board would cut the drive). Returns the time of the last <S>.
  std::uint64_t drive_until_saturated() {
    send("<E1>");
    for (int i = 0; i < 20 && port_.duty[0] < 255; ++i) {
      send("<S03E803E8>");
      run_ms(100);
    }
    EXPECT_EQ(port_.duty[0], 255);
    EXPECT_FALSE(board_.drive_faulted());
    const std::uint64_t last_command_us = now_us_;
    send("<S03E803E8>");
    return last_command_us;
  }
};

// Operator tryout: at 12.30 V under a varying load the state flipped F ↔ H seven times in 0.9 s. A state
// gets worse at its threshold, and better only 50 mV past it.
TEST_F(FailedEncoderBoardTest, TheBatteryStateDoesNotFlickerAtAThreshold) {
  auto state_after = [&](std::uint16_t mv) {
    port_.battery_mv = mv;
    run_ms(70);  // a control period
    return board_.battery_state();
  };
  EXPECT_EQ(state_after(12600), 'F');
  EXPECT_EQ(state_after(12290), 'H') << "below 12.30 V: half, at once";
  for (const std::uint16_t mv : {12310, 12290, 12340, 12300, 12320})
    EXPECT_EQ(state_after(mv), 'H') << mv << " mV, inside the band above 12.30 V";
  EXPECT_EQ(state_after(12350), 'F') << "50 mV past: full again";
  EXPECT_EQ(state_after(11790), 'L');
  EXPECT_EQ(state_after(11830), 'L');
  EXPECT_EQ(state_after(12600), 'F') << "a large rise skips the band of the state between";
  EXPECT_EQ(state_after(11290), 'L') << "one reading below 11.3 V is not yet empty";
  state_after(11290);
  state_after(11290);
  EXPECT_EQ(state_after(11290), 'E') << "four in a row are";
  EXPECT_EQ(state_after(11450), 'E') << "and stays so until 11.5 V";
  EXPECT_EQ(state_after(11500), 'L');
}

TEST_F(FailedEncoderBoardTest, WatchdogExpiryZeroesTheDriveWithinAMillisecond) {
  const std::uint64_t last_command_us = drive_until_saturated();
  ASSERT_EQ(port_.duty[0], 255);  // the failure: full duty and next to no measured speed
  ASSERT_LT(board_.measured_mradps(0), 10);
  // WHEN commands stop: up to the watchdog time (500 ms) the drive is kept ...
  run_ms(int((last_command_us + 500000 - now_us_) / 1000));
  EXPECT_EQ(port_.duty[0], 255);
  EXPECT_EQ(board_.counters().watchdog_stops, 0u);
  // ... THEN within a millisecond of expiry (review: it waited for the next control period, up to 65.6 ms
  // more) the drive is exactly zero, whatever the feedback says, with the drivers still enabled (a braked
  // stop, not a disable).
  run_ms(1);
  EXPECT_EQ(port_.duty[0], 0);
  EXPECT_EQ(port_.duty[1], 0);
  EXPECT_TRUE(port_.drivers_enabled);
  EXPECT_EQ(board_.reference_mradps(0), 0);
  EXPECT_TRUE(board_.watchdog_stopped());
  EXPECT_EQ(board_.counters().watchdog_stops, 1u);
  // AND it stays zero while the line is silent.
  run_ms(2000);
  EXPECT_EQ(port_.duty[0], 0);
  EXPECT_EQ(port_.duty[1], 0);
  EXPECT_EQ(board_.counters().watchdog_stops, 1u);
}

// Review: the MCU's UART handler dropped the receive-error flags, so in unchecked mode a garbled byte that
// still read as a hex digit changed a speed. A byte received with an error rejects its frame.
TEST_F(FailedEncoderBoardTest, AByteReceivedWithALineErrorRejectsItsFrame) {
  send("<E1>");
  port_.transmitted.clear();
  send("<S03E8");
  board_.receive_error();  // the next byte arrived with a framing error
  send("03E8>");
  EXPECT_EQ(port_.transmitted, "<NS1>");
  EXPECT_EQ(board_.reference_mradps(0), 0);
  port_.transmitted.clear();
  board_.receive_error();  // between frames: nothing to reject
  send("<S03E803E8>");
  EXPECT_EQ(port_.transmitted, "");
  EXPECT_EQ(board_.reference_mradps(0), 1000);
}

// Review: <E1> while enabled reset the references and the PI, so a host repeating its settings stopped a
// driving robot until its next <S>. It changes nothing.
TEST_F(FailedEncoderBoardTest, EnableWhileEnabledChangesNothing) {
  drive_until_saturated();
  run_ms(66);
  ASSERT_EQ(port_.duty[0], 255);
  send("<E1>");
  EXPECT_EQ(board_.reference_mradps(0), 1000);
  EXPECT_EQ(port_.duty[0], 255);
  run_ms(66);
  EXPECT_EQ(port_.duty[0], 255) << "still driving";
  EXPECT_EQ(board_.counters().frames_rejected, 0u);
}

TEST_F(FailedEncoderBoardTest, ANewSpeedCommandAfterAWatchdogStopStartsFromAResetIntegrator) {
  drive_until_saturated();
  run_ms(1000);  // watchdog stop
  ASSERT_EQ(port_.duty[0], 0);
  // WHEN a new <S> arrives THEN the PI restarts from zero: its first output is k_c·e + k_i·e (÷ 256), as from
  // power-up, not the saturated 255 it held before the stop.
  send("<S03E803E8>");
  run_ms(66);
  EXPECT_FALSE(board_.watchdog_stopped());
  EXPECT_EQ(port_.duty[0], (config_.default_kc + config_.default_ki) * 1000 / 256);
}

TEST_F(FailedEncoderBoardTest, WatchdogAlsoStopsAZeroReferenceTheIntegratorStillHolds) {
  drive_until_saturated();
  // GIVEN the host asked for zero speed and then fell silent: with no motion seen, the PI's error is zero and
  // its output would stay near full duty.
  send("<S00000000>");
  run_ms(300);
  ASSERT_GT(port_.duty[0], 200);
  // WHEN the watchdog expires THEN the drive is zero.
  run_ms(300);
  EXPECT_EQ(port_.duty[0], 0);
  EXPECT_EQ(port_.duty[1], 0);
  EXPECT_EQ(board_.counters().watchdog_stops, 1u);
}

// Review: a wheel that cannot turn (blocked, or an encoder that reads nothing) has no error once told to
// stop, and the PI holds the duty it wound up to, whatever the gains: the motor pushes on for as long as the
// host sends zero, and lurches when freed. At rest with a quarter of full duty or more at a check, it parks.
TEST_F(FailedEncoderBoardTest, AStopOfAWheelThatCannotTurnParksItsDrive) {
  drive_until_saturated();
  std::uint64_t parked_after_us = 0;
  for (int i = 0; i < 10; ++i) {  // the host keeps the link alive with zero references
    send("<S00000000>");
    const std::uint64_t before = now_us_;
    for (int ms = 0; ms < 100; ++ms) {
      run_ms(1);
      if (!parked_after_us && board_.parked()) parked_after_us = now_us_ - before + i * 100000;
    }
  }
  EXPECT_TRUE(board_.parked());
  EXPECT_EQ(port_.duty[0], 0);
  EXPECT_EQ(port_.duty[1], 0);
  EXPECT_GT(parked_after_us, 0u);
  EXPECT_LE(parked_after_us, 600000u) << "at the first check, 8 control periods into the stop";
  EXPECT_EQ(board_.counters().watchdog_stops, 0u) << "the stop's own check, not the watchdog";
}

// MCU review: driving, a wheel whose encoder reads nothing (unplugged) got full duty for as long as the host
// sent <S>, and the watchdog never fires while it does: the motor ran flat out (or pushed a blocked wheel).
// A second flat out without turning its way cuts both drives, held until the host says stop; then it drives
// again.
TEST_F(FailedEncoderBoardTest, AWheelDrivenFlatOutThatDoesNotTurnHasItsDriveCut) {
  drive_until_saturated();
  const std::uint64_t saturated_us = now_us_;
  std::uint64_t cut_us = 0;
  for (int i = 0; i < 30; ++i) {  // the host goes on asking for +1 rad/s for 3 s
    send("<S03E803E8>");
    for (int ms = 0; ms < 100; ++ms) {
      run_ms(1);
      if (!cut_us && board_.drive_faulted()) cut_us = now_us_;
    }
  }
  ASSERT_GT(cut_us, 0u) << "full duty on a wheel that does not turn, for as long as commands come";
  EXPECT_GE(cut_us - saturated_us, 900000u);
  EXPECT_LE(cut_us - saturated_us, 1200000u) << "a second flat out, in whole control periods";
  EXPECT_EQ(port_.duty[0], 0);
  EXPECT_EQ(port_.duty[1], 0) << "both wheels: one driven alone would spin the robot";
  EXPECT_TRUE(port_.drivers_enabled) << "a brake, not a disable";
  EXPECT_EQ(board_.counters().drive_faults, 1u);
  EXPECT_EQ(board_.counters().watchdog_stops, 0u);
  // WHEN the host says stop, and then drives again THEN the PI starts afresh.
  send("<S00000000>");
  run_ms(100);
  EXPECT_FALSE(board_.drive_faulted());
  send("<S03E803E8>");
  run_ms(70);
  EXPECT_EQ(port_.duty[0], (config_.default_kc + config_.default_ki) * 1000 / 256);
}

// Review: gains that never reach full duty (Ki 0; the thesis' Kc 2 / Ki 1 at a slow reference) ran a motor
// with an unplugged encoder open loop, or for 15 s before the flat-out rule. A quarter of full duty or more
// with not one count for a second is the same fault.
TEST_F(FailedEncoderBoardTest, AnUnpluggedEncoderUnderGainsThatNeverReachFullDutyIsCutToo) {
  for (const char* gains : {"<G1900>", "<G0201>"}) {  // Kc 25 / Ki 0 at 1 rad/s; the thesis' at 0.3 rad/s
    FailedEncoderPort port;
    port.unplugged = true;
    firmware::Board board(config_, port);
    const std::string command = std::string(gains) == "<G1900>" ? "<S03E803E8>" : "<S012C012C>";
    std::uint64_t t = 1000, quarter_us = 0, cut_us = 0;
    for (char c : std::string("<E1>") + gains)
      board.receive(c, t);
    for (int i = 0; i < 100 && !cut_us; ++i) {  // 10 s at most
      for (char c : command)
        board.receive(c, t);
      for (int ms = 0; ms < 100; ++ms) {
        board.service(t += 1000);
        if (!quarter_us && 4 * std::abs(port.duty[0]) >= 255) quarter_us = t;
        if (!cut_us && board.drive_faulted()) cut_us = t;
      }
    }
    ASSERT_GT(quarter_us, 0u) << gains;
    ASSERT_GT(cut_us, 0u) << gains << ": an unplugged encoder's motor ran open loop";
    EXPECT_LE(cut_us - quarter_us, 1200000u) << gains << ": a second at a quarter of full duty, no count";
    EXPECT_EQ(port.duty[0], 0) << gains;
    EXPECT_EQ(port.duty[1], 0) << gains;
  }
}

TEST_F(FailedEncoderBoardTest, DisableZeroesTheDriveOnTheCommandItself) {
  drive_until_saturated();
  // WHEN <E0> arrives THEN drive and drivers are off at once, before any control period.
  send("<E0>");
  EXPECT_EQ(port_.duty[0], 0);
  EXPECT_EQ(port_.duty[1], 0);
  EXPECT_FALSE(port_.drivers_enabled);
  // AND re-enabling starts from zero, not from the old integrator.
  send("<E1><S03E803E8>");
  run_ms(66);
  EXPECT_EQ(port_.duty[0], (config_.default_kc + config_.default_ki) * 1000 / 256);
}

TEST_F(FailedEncoderBoardTest, EmptyBatteryZeroesTheDriveAfterFourReadings) {
  drive_until_saturated();
  // Review: one low reading (an ADC sample at the PWM's worst phase) disabled a driving robot. It does not.
  port_.battery_mv = 11250;
  run_ms(66);
  port_.battery_mv = 11700;
  for (int i = 0; i < 8; ++i) {
    send("<S03E803E8>");
    run_ms(66);
  }
  EXPECT_TRUE(board_.enabled());
  EXPECT_EQ(port_.duty[0], 255);
  // WHEN the battery reads empty (11.0 V < 11.3 V) while commands keep coming THEN the fourth control period
  // disables with zero duty.
  port_.battery_mv = 11000;
  send("<S03E803E8>");
  run_ms(66 * 3);
  EXPECT_TRUE(board_.enabled());
  send("<S03E803E8>");
  run_ms(66);
  EXPECT_EQ(board_.battery_state(), 'E');
  EXPECT_EQ(port_.duty[0], 0);
  EXPECT_EQ(port_.duty[1], 0);
  EXPECT_FALSE(port_.drivers_enabled);
  EXPECT_FALSE(board_.enabled());
}

// Telemetry the line cannot carry: one S/P/V set is 38 bytes (47 with checks), 10 bits each at 8N1.
TEST_F(FailedEncoderBoardTest, RefusesATelemetryPeriodTheBaudRateCannotCarry) {
  const auto replies = [&](const std::string& frames) {
    port_.transmitted.clear();
    send(frames);
    return std::exchange(port_.transmitted, {});
  };
  // GIVEN 9600 baud, unchecked: 38 · 10 / 9600 = 39.6 ms, so 39 ms is refused and 40 ms accepted.
  EXPECT_EQ(protocol::min_telemetry_ms(9600, false), 40u);
  EXPECT_EQ(replies("<R0027>"), "<NR3>");
  EXPECT_EQ(board_.telemetry_ms(), protocol::kDefaultTelemetryMs);  // the old period stays
  EXPECT_EQ(replies("<R0028>"), "");
  EXPECT_EQ(board_.telemetry_ms(), 40);
  // Checks on would need 47 · 10 / 9600 = 49.0 ms: <K1> is refused while the period is shorter.
  EXPECT_NE(replies("<K1>").find("<NK3>"), std::string::npos);
  EXPECT_FALSE(board_.check_mode());
  EXPECT_EQ(replies("<R0031>"), "");  // 49 ms
  EXPECT_EQ(replies("<K1>"), "");
  EXPECT_TRUE(board_.check_mode());
  // With checks on, 48 ms is refused (checked NAK), 49 ms accepted.
  char frame[protocol::kMaxFrameBytes];
  const std::string r48(frame, protocol::encode_u16(frame, 'R', 48, true));
  const std::string nak(frame, protocol::encode_reject(frame, 'R', Reject::kOutOfRange, true));
  EXPECT_EQ(replies(r48), nak);
  EXPECT_EQ(board_.telemetry_ms(), 49);
  // AND the telemetry actually keeps the accepted period: 20 sets in 20 × 49 ms.
  port_.transmitted.clear();
  run_ms(20 * 49);
  std::size_t sets = 0;
  for (std::size_t at = port_.transmitted.find("<V"); at != std::string::npos;
       at = port_.transmitted.find("<V", at + 1))
    ++sets;
  EXPECT_EQ(sets, 20u);
}

// `seconds` of the board against its simulated drive train, the host renewing `command` every 100 ms;
// `each_ms` after every millisecond.
void drive_for(firmware::Board& board, firmware::SimulatedDriveTrainPort& port, std::uint64_t& now_us,
               const std::function<std::string(int)>& command, int seconds,
               const std::function<void()>& each_ms) {
  for (int i = 0; i < seconds * 10; ++i) {
    for (char c : command(i))
      board.receive(c, now_us);
    for (int ms = 0; ms < 100; ++ms) {
      now_us += 1000;
      board.service(now_us);
      port.step_physics(0.001);
      port.take_transmit(1000);
      each_ms();
    }
  }
}

// An encoder wired the other way round: the PI's feedback is positive and the motor runs away at full duty.
// The board cuts it within a second and a half of the command, and the wheel brakes to rest.
class ReversedLeftEncoderPort final : public firmware::SimulatedDriveTrainPort {
 public:
  std::int32_t encoder_counts(int wheel) override {
    const std::int32_t counts = SimulatedDriveTrainPort::encoder_counts(wheel);
    return wheel == 0 ? -counts : counts;
  }
};

TEST(BoardDriveFault, AWheelWhoseEncoderIsReversedIsCutNotRunAway) {
  ReversedLeftEncoderPort port;
  firmware::BoardConfig config;
  firmware::Board board(config, port);
  std::uint64_t now_us = 1000, cut_us = 0;
  for (char c : std::string("<E1>"))
    board.receive(c, now_us);
  drive_for(
      board, port, now_us, [](int) { return std::string("<S03E803E8>"); }, 3,
      [&] {
        if (!cut_us && board.drive_faulted()) cut_us = now_us;
      });
  ASSERT_GT(cut_us, 0u);
  EXPECT_LE(cut_us, 1500000u);
  EXPECT_NEAR(port.drive_train().left_speed_radps(), 0.0, 0.05) << "braked to rest, not running away";
}

// A healthy wheel reversed at full speed, back and forth with the default and with stiff gains, is flat out
// for a moment each time (a plant time constant, 0.1 s): never a fault. (The thesis' Kc 2, Ki 1 never reach
// full duty in these reversals.)
TEST(BoardDriveFault, FullSpeedReversalsOfHealthyWheelsAreNoFault) {
  for (const char* gains : {"<G0805>", "<GFFFF>"}) {
    firmware::SimulatedDriveTrainPort port;
    firmware::BoardConfig config;
    firmware::Board board(config, port);
    std::uint64_t now_us = 1000;
    for (char c : std::string("<E1>") + gains)
      board.receive(c, now_us);
    bool flat_out = false;
    drive_for(
        board, port, now_us,
        [](int i) {
          return std::string((i / 10) % 2 ? "<SF3A80C58>" : "<S0C58F3A8>");
        },  // ±3.16 rad/s, each second
        6, [&] { flat_out |= board.duty(0) == 255 || board.duty(0) == -255; });
    EXPECT_TRUE(flat_out) << gains << ": the reversals must drive the loop to full duty to test anything";
    EXPECT_EQ(board.counters().drive_faults, 0u) << gains;
  }
}

// Review: a flood of requests (each <> draws a 5-byte <N?1>) filled the MCU's transmit buffer and single
// bytes were dropped mid-frame; the host port's queue had no bound, and replies came seconds late. Both
// queue a frame whole or not at all, within the MCU's 512 bytes; the board now hands the port no more replies
// than the line carries before the next telemetry set, and keeps 8 waiting.
TEST(BoardLine, AFloodOfRequestsDropsWholeRepliesAndTheQueueStaysBounded) {
  firmware::SimulatedDriveTrainPort port;
  firmware::BoardConfig config;
  firmware::Board board(config, port);
  for (int i = 0; i < 1000; ++i)
    for (char c : std::string("<>"))
      board.receive(c, 1000);
  // The first set is due 66 ms on: 63 bytes at 9600 baud and a reply's 10-byte overrun, 14 whole <N?1>; 8
  // more wait their turn.
  EXPECT_EQ(port.transmit_pending(), 70u);
  EXPECT_EQ(board.counters().replies_dropped, 1000u - 14u - 8u);
  EXPECT_EQ(board.counters().frames_rejected, 1000u);
  const std::string queued = port.take_transmit(port.transmit_pending());
  std::string whole;
  for (std::size_t i = 0; i < queued.size() / 5; ++i)
    whole += "<N?1>";
  EXPECT_EQ(queued, whole) << "whole frames only";
}

// The board and its host port on a serial line run at the line's pace both ways (10 bits a byte), on the
// simulated clock, a millisecond at a time as the host ports service it: what the host sends is fed in no
// faster than the line carries it, and what it receives is kept with the millisecond it arrived whole.
class PacedLine {
 public:
  firmware::SimulatedDriveTrainPort port;
  firmware::BoardConfig config;
  firmware::Board board{config, port};
  std::uint64_t now_us = 1000;
  std::string received;  // everything the host has received
  int ms = 0;            // milliseconds run

  // Queues `bytes` for the host to send (at the line's pace, after what is queued).
  void send(const std::string& bytes) { to_send_ += bytes; }
  // Sends `<R…>` and runs until the board has taken it (200 ms).
  void set_period(const std::string& frame) {
    send(frame);
    run_ms(200);
  }
  // Runs `count` milliseconds; `flood` (when not empty) is sent over and over whenever nothing else is.
  void run_ms(int count, const std::string& flood = "") {
    const double bytes_per_ms = config.baud / (protocol::kBitsPerByte * 1000.0);  // 0.96 at 9600 baud
    for (int i = 0; i < count; ++i, ++ms) {
      now_us += 1000;
      if (to_send_.empty() && flood.empty())
        rx_credit_ = std::min(rx_credit_, 1.0);  // an idle line saves none
      for (rx_credit_ += bytes_per_ms; rx_credit_ >= 1 && (!to_send_.empty() || !flood.empty());
           rx_credit_ -= 1) {
        if (to_send_.empty()) to_send_ = flood;
        board.receive(to_send_[0], now_us);
        to_send_.erase(0, 1);
      }
      board.service(now_us);
      port.step_physics(0.001);
      tx_credit_ += bytes_per_ms;
      const std::string out = port.take_transmit(static_cast<std::size_t>(tx_credit_));
      tx_credit_ -= static_cast<double>(out.size());
      if (port.transmit_pending() == 0 && tx_credit_ > 1) tx_credit_ = 1;
      for (char c : out) {
        received += c;
        if (c == '>') arrived_ms_.push_back(ms + 1);
      }
    }
  }
  // The host-side millisecond at which each whole frame that starts with `prefix` arrived, from byte `from`.
  std::vector<int> arrivals(const std::string& prefix, std::size_t from = 0) const {
    std::vector<int> when;
    std::size_t frame = 0;
    for (std::size_t at = 0; at < received.size(); ++at) {
      if (received[at] != '>') continue;
      const std::size_t begin = received.rfind('<', at);
      if (begin != std::string::npos && begin >= from && received.compare(begin, prefix.size(), prefix) == 0)
        when.push_back(arrived_ms_[frame]);
      ++frame;
    }
    return when;
  }
  // Frames received whole, from byte `from`.
  std::vector<std::string> frames(std::size_t from = 0) const {
    std::vector<std::string> out;
    for (std::size_t at = received.find('<', from); at != std::string::npos;
         at = received.find('<', at + 1)) {
      const std::size_t end = received.find('>', at);
      if (end == std::string::npos) break;
      out.push_back(received.substr(at, end - at + 1));
    }
    return out;
  }

 private:
  std::string to_send_;
  double rx_credit_ = 0, tx_credit_ = 0;
  std::vector<int> arrived_ms_;  // per '>' received
};

// Firmware review: replies are drawn by the host, telemetry by the clock. A host flooding the line with bad
// frames at 9600 baud (each <> draws a 5-byte <N?1>, 2.5 times what it took to send) filled the transmit
// buffer with NAKs, and the telemetry sets behind them were dropped whole: 4 of 151 sets reached the host in
// these 10 s.
TEST(BoardLine, AFloodOfBadFramesAtTheLineRateLeavesTheTelemetryOnTime) {
  PacedLine line;
  line.run_ms(10000, "<>");
  line.received += line.port.take_transmit(line.port.transmit_pending());  // what was still queued at the end
  // THEN every telemetry set of the 10 s came through on time: set k is due at 68 + 66·k ms (the first
  // service at 2 ms, then one period), and its <S…> is on the line within 24 ms of that (its own 11 bytes,
  // at most the replies' 10-byte overrun ahead of it, a 1 ms tick)
  const std::vector<int> speed_frame_ms = line.arrivals("<S");
  ASSERT_EQ(speed_frame_ms.size(), 151u) << "10 s at one set every 66 ms";
  int latest_ms = 0;
  for (std::size_t k = 0; k < speed_frame_ms.size(); ++k) {
    const int due_ms = 68 + 66 * static_cast<int>(k);
    EXPECT_GE(speed_frame_ms[k], due_ms) << "set " << k;
    latest_ms = std::max(latest_ms, speed_frame_ms[k] - due_ms);
  }
  EXPECT_LE(latest_ms, 24);
  EXPECT_EQ(line.port.frames_dropped(), 0u) << "nothing dropped by the full buffer";
  // and the flood was still answered, as far as the line had room
  std::size_t naks = 0;
  for (const std::string& frame : line.frames())
    naks += frame == "<N?1>";
  const firmware::BoardCounters& counters = line.board.counters();
  EXPECT_GT(naks, 500u);
  EXPECT_GT(counters.replies_dropped, 0u);
  EXPECT_LE(counters.frames_rejected - naks - counters.replies_dropped, 8u) << "waiting";
}

// At a long period the line has room for more than the transmit buffer holds: replies still never fill it
// (review: at 1000 ms, 200 <> left 510 bytes queued and 98 replies dropped by the port, none counted).
TEST(BoardLine, AtALongPeriodRepliesStillNeverFillTheTransmitBuffer) {
  PacedLine line;
  line.set_period("<R03E8>");
  ASSERT_EQ(line.board.telemetry_ms(), 1000);
  for (int i = 0; i < 200; ++i)
    for (char c : std::string("<>"))
      line.board.receive(c, line.now_us);
  EXPECT_LE(line.port.transmit_pending(), 128u);
  line.run_ms(3000);
  EXPECT_EQ(line.port.frames_dropped(), 0u);
  const firmware::BoardCounters& counters = line.board.counters();
  std::size_t naks = 0;
  for (const std::string& frame : line.frames())
    naks += frame == "<N?1>";
  EXPECT_EQ(naks + counters.replies_dropped, 200u) << "each reply sent or counted";
  EXPECT_GE(line.arrivals("<S").size(), 3u) << "the sets of the 3 s";
}

// The other side of the rule above: a reply that finds the line busy waits for it and is not dropped (a host
// reads a missing <NR3> as its period in force). At 50 ms a set fills the line for 39.6 ms of every 50.
TEST(BoardLine, AReplyThatFindsTheLineBusyWaitsForItAndIsNotDropped) {
  PacedLine line;
  line.set_period("<R0032>");
  ASSERT_EQ(line.board.telemetry_ms(), 50);
  int answered = 0;
  for (int request = 0; request < 20; ++request) {
    // WHEN a refused <R0001> and a <Q> arrive just after a set went to the UART (the line busy 39 ms on)
    while (line.port.transmit_pending() < 30)
      line.run_ms(1);
    const std::size_t from = line.received.size();
    for (char c : std::string("<R0001><Q>"))
      line.board.receive(c, line.now_us);
    line.run_ms(120);
    // THEN both are answered within 120 ms
    const std::vector<std::string> frames = line.frames(from);
    answered += std::count(frames.begin(), frames.end(), "<NR3>") == 1 &&
                std::count(frames.begin(), frames.end(), "<I0103>") == 1;
  }
  EXPECT_EQ(answered, 20);
  EXPECT_EQ(line.board.counters().replies_dropped, 0u);
  EXPECT_EQ(line.port.frames_dropped(), 0u);
  EXPECT_EQ(line.board.telemetry_ms(), 50) << "the refused period did not take";
}

// At the shortest period the line carries, 40 ms (a set takes 39.6 ms of it), a lone request is still
// answered within a period: a reply may run one reply's length past the next set's time (review: waiting
// for an idle line, a <Q> waited up to 720 ms).
TEST(BoardLine, AtTheShortestPeriodALoneRequestIsAnsweredWithinAPeriod) {
  PacedLine line;
  line.set_period("<R0028>");
  ASSERT_EQ(line.board.telemetry_ms(), 40);
  int slowest_ms = 0;
  for (int phase_ms = 0; phase_ms < 40; phase_ms += 3) {
    line.run_ms(2000 + phase_ms);  // the line back to telemetry alone, then a request at another phase
    const int asked_ms = line.ms;
    const std::size_t from = line.received.size();
    for (char c : std::string("<Q>"))
      line.board.receive(c, line.now_us);
    line.run_ms(200);
    const std::vector<int> answered = line.arrivals("<I0103>", from);
    ASSERT_EQ(answered.size(), 1u) << "phase " << phase_ms;
    slowest_ms = std::max(slowest_ms, answered[0] - asked_ms);
  }
  EXPECT_LE(slowest_ms, 40 + 8) << "a set ahead of it, and its own 7 bytes";
  EXPECT_EQ(line.port.frames_dropped(), 0u);
}

// A reply is encoded when it goes to the UART, in the check mode then: NAKs queued while a set went out and
// then sent after a <K1> are checked, as the host, which reads checked frames from its <K1> on, can take them
// (review: they went out unchecked, were dropped by the host and counted as a board without checks).
TEST(BoardLine, RepliesWaitingAcrossAK1AreSentChecked) {
  PacedLine line;
  line.run_ms(100);
  while (line.port.transmit_pending() < 30)
    line.run_ms(1);
  for (int i = 0; i < 11; ++i)
    for (char c : std::string("<>"))
      line.board.receive(c, line.now_us);
  const std::size_t sent_unchecked = line.received.size() + line.port.transmit_pending();
  char k1[protocol::kMaxFrameBytes];
  for (char c : std::string(k1, protocol::encode_flag(k1, 'K', true, true)))
    line.board.receive(c, line.now_us);
  ASSERT_TRUE(line.board.check_mode());
  line.run_ms(500);
  int checked_naks = 0;
  for (const std::string& frame : line.frames(sent_unchecked)) {
    EXPECT_NE(frame.find('*'), std::string::npos) << frame << ": unchecked after <K1>";
    checked_naks += frame.rfind("<N?1*", 0) == 0;
  }
  EXPECT_GT(checked_naks, 0) << "some NAKs waited across the <K1>";
  int unchecked_naks = 0;  // handed to the UART before the <K1>: unchecked then, rightly
  for (const std::string& frame : line.frames())
    unchecked_naks += frame == "<N?1>";
  EXPECT_EQ(unchecked_naks + checked_naks + int(line.board.counters().replies_dropped), 11);
}

TEST(BoardLine, ASlowerLineStartsWithAPeriodItCarries) {
  // GIVEN 4800 baud: one set takes 38 · 10 / 4800 = 79.2 ms, more than the default 66 ms (review: the
  // replies fell 1.7 s behind in 10 s). The board starts at 80 ms.
  FailedEncoderPort port;
  firmware::BoardConfig config;
  config.baud = 4800;
  firmware::Board board(config, port);
  EXPECT_EQ(board.telemetry_ms(), 80);
  config.baud = 9600;
  firmware::Board standard(config, port);
  EXPECT_EQ(standard.telemetry_ms(), protocol::kDefaultTelemetryMs);
  EXPECT_TRUE(protocol::is_standard_baud(4800));
  EXPECT_FALSE(protocol::is_standard_baud(300));
}

TEST(BoardLine, AFasterLineCarriesShorterPeriods) {
  // GIVEN 115200 baud: one set takes 3.3 ms, so the protocol's own minimum, 10 ms, is the bound.
  FailedEncoderPort port;
  firmware::BoardConfig config;
  config.baud = 115200;
  firmware::Board board(config, port);
  for (char c : std::string("<R0009><R000A>"))
    board.receive(c, 1000);
  EXPECT_EQ(port.transmitted, "<NR3>");
  EXPECT_EQ(board.telemetry_ms(), 10);
}

// Review: the MCU port halved the QEI's 32-bit edge register read as int32, so the count jumped by 2^31 when
// the register passed 2^31 (17.7 h one way at full speed) and the speed across the jump was a full-reverse
// kick. The counts stay continuous across both of the register's wraps, either way.
TEST(EncoderCounts, StayContinuousAcrossTheRegistersWraps) {
  for (const std::int64_t step : {std::int64_t(1) << 20, -(std::int64_t(1) << 20), std::int64_t(7)}) {
    firmware::EdgeCounter counter(2);
    std::uint32_t raw = 0;
    std::int32_t last = counter.counts(raw);
    std::int64_t edges = 0;
    // From 0 past ±2^31 and ±2^32 edges (with 7 edges a step: odd edges floor consistently).
    const int steps = step == 7 ? 1000 : 8200;
    for (int i = 0; i < steps; ++i) {
      raw = static_cast<std::uint32_t>(raw + static_cast<std::uint32_t>(step));
      edges += step;
      const std::int32_t now = counter.counts(raw);
      const std::int64_t expected_counts = edges >= 0 ? edges / 2 : -((-edges - 1) / 2) - 1;
      ASSERT_EQ(now, static_cast<std::int32_t>(static_cast<std::uint32_t>(expected_counts))) << i;
      ASSERT_LE(std::abs(std::int64_t(firmware::count_difference(now, last))), std::abs(step) / 2 + 1) << i;
      last = now;
    }
  }
}

// The board's speed across its counter's wrap (INT32_MAX → INT32_MIN): continuous, never a reverse drive.
class WrappingEncoderPort final : public firmware::BoardPort {
 public:
  std::int32_t encoder_counts(int) override {
    return static_cast<std::int32_t>(static_cast<std::uint32_t>(start) + static_cast<std::uint32_t>(counts));
  }
  void set_drive(int wheel, std::int16_t d) override { duty[wheel] = d; }
  void enable_drivers(bool) override {}
  std::uint16_t battery_millivolts() override { return 12600; }
  void uart_write(const char*, std::size_t) override {}
  std::size_t uart_pending() override { return 0; }
  std::int32_t start = INT32_MAX - 20000;
  std::int64_t counts = 0;
  std::int16_t duty[2] = {0, 0};
};

TEST(EncoderCounts, TheBoardsSpeedIsContinuousAcrossTheCountersWrap) {
  WrappingEncoderPort port;
  firmware::BoardConfig config;
  firmware::Board board(config, port);
  std::uint64_t now_us = 1000;
  for (char c : std::string("<E1>"))
    board.receive(c, now_us);
  // The wheels turn at 1 rad/s (5.34 counts/ms), commanded at 1 rad/s, for 10 s: past the wrap at 3.7 s.
  double exact_counts = 0;
  for (int ms = 0; ms < 10000; ++ms) {
    if (ms % 50 == 0)
      for (char c : std::string("<S03E803E8>"))
        board.receive(c, now_us);
    now_us += 1000;
    exact_counts += 1.0 * protocol::kCountsPerWheelRev / (2 * M_PI) / 1000.0;
    port.counts = static_cast<std::int64_t>(exact_counts);
    board.service(now_us);
    if (ms > 1000) {
      ASSERT_NEAR(board.measured_mradps(0), 1000, 30) << ms << " ms";
      ASSERT_GE(port.duty[0], 0) << ms << " ms";
    }
  }
  EXPECT_LT(port.encoder_counts(0), 0) << "the counter wrapped";
}

}  // namespace
}  // namespace aumer
