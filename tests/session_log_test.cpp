// The session log and the recorded-video source: MCAP written from the specification and read back by an
// independent reader here (records, chunk CRCs, a file cut short), CSV rows, and a recording replayed through
// the file camera into the estimator.
#include <gtest/gtest.h>

#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>
#include <optional>
#include <sstream>

#include "app/log/mcap_camera.h"
#include "app/log/mcap_reader.h"
#include "app/log/mcap_writer.h"
#include "app/log/session_log.h"
#include "app/version/version.h"
#include "core/sim/ceiling_renderer.h"
#include "core/vision/ceiling_estimator.h"
#include "hal/camera.h"
#include "tests/support.h"

namespace aumer::app {
namespace {

namespace fs = std::filesystem;

std::string read_all(const fs::path& path) {
  std::ifstream file(path, std::ios::binary);
  std::stringstream text;
  text << file.rdbuf();
  return text.str();
}

using test::McapSummary;
using test::read_mcap;

TEST(Mcap, Crc32MatchesTheStandardCheckValue) {
  EXPECT_EQ(crc32("123456789", 9), 0xCBF43926u);  // the CRC-32/ISO-HDLC check value
}

TEST(Mcap, WritesChunksAFooterAndStaysReadableWhenCutShort) {
  const fs::path path = fs::path(testing::TempDir()) / "test.mcap";
  {
    McapWriter writer;
    std::string error;
    ASSERT_TRUE(writer.open(path.string(), error)) << error;
    const auto channel = writer.add_channel("/test", "Test", R"({"type":"object"})");
    for (int i = 0; i < 30; ++i) {
      writer.write(channel, 1'000'000'000ull + i * 100'000'000ull, "{\"i\": " + std::to_string(i) + "}");
      if (i % 10 == 9) writer.flush_chunk();
    }
    writer.close();
  }
  const std::string data = read_all(path);
  const McapSummary whole = read_mcap(data);
  EXPECT_TRUE(whole.magic_ok);
  EXPECT_TRUE(whole.footer_ok);
  EXPECT_EQ(whole.schemas, 1);
  EXPECT_EQ(whole.channels, 1);
  EXPECT_EQ(whole.chunks, 3);
  EXPECT_EQ(whole.messages, 30);
  EXPECT_EQ(whole.bad_chunk_crcs, 0);
  EXPECT_EQ(nlohmann::json::parse(whole.payloads[29])["i"], 29);
  // Cut in the middle of the third chunk (a crash): the first two chunks are intact.
  const McapSummary cut = read_mcap(data.substr(0, data.find("{\"i\": 25}")));
  EXPECT_EQ(cut.messages, 20);
  EXPECT_EQ(cut.bad_chunk_crcs, 0);
  // The product's reader: the whole file is whole; the cut one gives its 20 and says where it stops; one
  // whose second chunk's length is damaged, its closing magic intact, is refused, not read as a shorter
  // session (researcher tryout).
  std::vector<McapMessage> messages;
  std::string error;
  std::size_t cut_at = 1;
  ASSERT_TRUE(read_mcap_messages(data, "whole.mcap", {}, messages, error, &cut_at)) << error;
  EXPECT_EQ(messages.size(), 30u);
  EXPECT_EQ(cut_at, 0u);
  messages.clear();
  const std::string cut_bytes = data.substr(0, data.find("{\"i\": 25}"));
  ASSERT_TRUE(read_mcap_messages(cut_bytes, "cut.mcap", {}, messages, error, &cut_at)) << error;
  EXPECT_EQ(messages.size(), 20u);
  EXPECT_GT(cut_at, 8u);
  EXPECT_LT(cut_at, cut_bytes.size());
  std::string damaged = data;
  const std::size_t second_chunk =
      damaged.find('\x06', damaged.find("{\"i\": 9}"));  // the opcode after chunk 1
  ASSERT_NE(second_chunk, std::string::npos);
  damaged[second_chunk + 8] = '\x01';  // the length's top byte: far past the end
  // Cut just after a whole record, as a killed writer leaves it (review: said byte 8): both readers name the
  // byte where the records stop.
  messages.clear();
  ASSERT_TRUE(read_mcap_messages(data.substr(0, second_chunk), "aligned.mcap", {}, messages, error, &cut_at));
  EXPECT_EQ(cut_at, second_chunk);
  EXPECT_EQ(messages.size(), 10u);
  const fs::path aligned = fs::path(testing::TempDir()) / "aligned.mcap";
  std::ofstream(aligned, std::ios::binary) << data.substr(0, second_chunk);
  messages.clear();
  ASSERT_TRUE(scan_mcap_file(aligned.string(), {}, {}, messages, error, &cut_at)) << error;
  EXPECT_EQ(cut_at, second_chunk);
  EXPECT_EQ(messages.size(), 10u);
  messages.clear();
  EXPECT_FALSE(read_mcap_messages(damaged, "damaged.mcap", {}, messages, error, &cut_at));
  EXPECT_NE(error.find("damaged.mcap: damaged: the record at byte " + std::to_string(second_chunk)),
            std::string::npos)
      << error;
}

TEST(SessionLog, WritesTheConventionsColumnsAndFlushesWithinASecond) {
  const fs::path dir = fs::path(testing::TempDir()) / "session_log";
  fs::remove_all(dir);
  SessionLog log;
  std::string error;
  ASSERT_TRUE(log.open(dir.string(), error)) << error;
  EngineSnapshot s;
  for (int i = 0; i < 150; ++i) {  // 1.5 s at 100 Hz
    s.now_us = 5'000'000 + i * 10'000;
    s.cmd_v_mps = i >= 100 ? 0.2 : 0.0;
    log.write(s);
  }
  // Not closed (a crash now): what is on disk already holds the rows up to the last flush, at most 1 s back.
  const std::string csv = read_all(dir / "session.csv");
  EXPECT_EQ(csv.rfind("t_s,mode,cmd_v_mps,cmd_omega_radps", 0), 0u);
  const auto rows = std::count(csv.begin(), csv.end(), '\n') - 1;
  EXPECT_GE(rows, 50);
  EXPECT_GE(read_mcap(read_all(dir / "session.mcap")).messages, 50);
  log.close();
  const std::string closed = read_all(dir / "session.csv");
  EXPECT_EQ(std::count(closed.begin(), closed.end(), '\n') - 1, 150);
  EXPECT_NE(closed.find(",manual,0.2000,"), std::string::npos);
  EXPECT_TRUE(read_mcap(read_all(dir / "session.mcap")).footer_ok);
}

// Operator tryout: two consoles given one --log tore each other's rows and made the MCAP unreadable, both
// saying "ok". The second is refused before it truncates anything; once the first closes, the folder is free.
TEST(SessionLog, ASecondSessionInTheSameFolderIsRefusedAndTheFirstsLogKept) {
  const fs::path dir = fs::path(testing::TempDir()) / "log_twice";
  fs::remove_all(dir);
  std::string error;
  SessionLog first;
  ASSERT_TRUE(first.open(dir.string(), error)) << error;
  EngineSnapshot s;
  s.now_us = 1000000;
  first.write(s);
  const auto size = fs::file_size(dir / "session.csv");  // the header at least, flushed at the open
  ASSERT_GT(size, 0u);
  SessionLog second;
  EXPECT_FALSE(second.open(dir.string(), error));
  EXPECT_NE(error.find("another aumer session is writing to '" + dir.string() + "'"), std::string::npos)
      << error;
  EXPECT_EQ(fs::file_size(dir / "session.csv"), size) << "the first session's rows were truncated";
  EXPECT_FALSE(first.open((dir / "elsewhere").string(), error)) << "a log opened again";
  EXPECT_NE(error.find("already logs to"), std::string::npos) << error;
  first.close();
  // Once the first has closed, its log is still not replaced (researcher tryout: a second run with the same
  // --log replaced the first's files without a word); a new folder is needed.
  SessionLog third;
  EXPECT_FALSE(third.open(dir.string(), error));
  EXPECT_NE(error.find("'" + dir.string() + "' already holds a session's log (session.csv)"),
            std::string::npos)
      << error;
  EXPECT_GE(fs::file_size(dir / "session.csv"), size) << "the first session's rows are kept";
  fs::rename(dir / "session.csv", dir / "kept.csv");
  EXPECT_FALSE(third.open(dir.string(), error)) << "the MCAP is kept too";
  fs::rename(dir / "session.mcap", dir / "kept.mcap");
  EXPECT_TRUE(third.open(dir.string(), error)) << error;
}

// Operator tryout: vision_ok stayed 1 for the 15 s a camera was down, and read 1 for a frame the filter had
// rejected. A row's vision_ok is an estimate the filter took, from a frame less than a second old.
TEST(SessionLog, VisionOkIsAnAcceptedEstimateOfAFreshFrame) {
  const fs::path dir = fs::path(testing::TempDir()) / "session_log_vision";
  fs::remove_all(dir);
  SessionLog log;
  std::string error;
  ASSERT_TRUE(log.open(dir.string(), error)) << error;
  EngineSnapshot s;
  vision::PoseEstimate estimate;
  estimate.ok = true;
  estimate.lateral_m = 0.05;
  s.estimate = estimate;
  s.estimate_accepted = true;
  s.frame_sequence = 1;
  s.frame_capture_us = 5'000'000;
  for (const std::uint64_t now_us : {5'050'000, 5'900'000, 6'100'000, 20'000'000}) {  // then the camera died
    s.now_us = now_us;
    log.write(s);
  }
  s.frame_sequence = 2;
  s.frame_capture_us = s.now_us = 20'010'000;
  s.estimate_accepted = false;  // outside the χ² gate
  log.write(s);
  log.close();
  std::stringstream csv(read_all(dir / "session.csv"));
  std::string line;
  std::getline(csv, line);
  std::vector<std::string> names;
  for (std::stringstream header(line); std::getline(header, line, ',');)
    names.push_back(line);
  const auto column = std::find(names.begin(), names.end(), "vision_ok") - names.begin();
  std::vector<std::string> vision_ok;
  while (std::getline(csv, line)) {
    std::stringstream row(line);
    std::string cell;
    for (int i = 0; i <= column; ++i)
      std::getline(row, cell, ',');
    vision_ok.push_back(cell);
  }
  EXPECT_EQ(vision_ok, (std::vector<std::string>{"1", "1", "0", "0", "0"}))
      << "fresh, fresh, 1.1 s old, 15 s old, rejected";
}

// Operator tryout: the event said at the open (a motor-board port that does not exist), a few microseconds
// before the first row, was logged at t_s 18446744073709.5, an unsigned difference gone below zero.
TEST(SessionLog, AnEventSaidBeforeTheFirstRowIsLoggedJustBeforeZero) {
  const fs::path dir = fs::path(testing::TempDir()) / "session_log_early_event";
  fs::remove_all(dir);
  SessionLog log;
  std::string error;
  ASSERT_TRUE(log.open(dir.string(), error)) << error;
  EngineSnapshot s;
  s.now_us = 1'000'000;
  s.events.push_back({999'990, "motor board: /dev/ttyUSB9: No such file or directory"});
  log.write(s);
  s.events.clear();
  s.now_us = 1'010'000;
  log.write(s);
  log.close();
  bool found = false;
  for (const std::string& payload : read_mcap(read_all(dir / "session.mcap")).payloads) {
    if (payload.find("/dev/ttyUSB9") == std::string::npos || payload.find("\"t_s\"") == std::string::npos)
      continue;
    const auto event = nlohmann::json::parse(payload);
    EXPECT_NEAR(event.at("t_s").get<double>(), -10e-6, 1e-9) << payload;
    found = true;
  }
  EXPECT_TRUE(found);
}

// Researcher tryout: an image's timestamp was the step that received it, so Foxglove showed it (and its
// annotations) half a second late against /tf at 0.5 s latency; and the battery read 0 V before any
// telemetry. The image keeps the step as its log time (the replay pairs it with that step's /aumer/vision),
// stamped with its capture; no telemetry, no voltage.
TEST(SessionLog, AnImageIsStampedWithItsCaptureAndAnUnknownBatteryHasNoVoltage) {
  const fs::path dir = fs::path(testing::TempDir()) / "session_log_stamps";
  fs::remove_all(dir);
  SessionLog log;
  std::string error;
  ASSERT_TRUE(log.open(dir.string(), error)) << error;
  EngineSnapshot s;
  vision::PoseEstimate estimate;
  estimate.ok = false;
  estimate.error = "no runners";
  s.estimate = estimate;
  s.frame = cv::Mat(24, 32, CV_8UC1, cv::Scalar(128));
  s.frame_sequence = 1;
  s.frame_capture_us = 5'000'000;
  s.now_us = 5'500'000;
  log.write(s);
  log.close();
  std::vector<McapMessage> messages;
  const fs::path mcap = dir / "session.mcap";
  ASSERT_TRUE(read_mcap_messages(read_all(mcap), mcap.string(),
                                 {"/camera/image", "/camera/annotations", "/aumer/state"}, messages, error))
      << error;
  int images = 0, annotations = 0;
  for (const McapMessage& m : messages) {
    const auto j = nlohmann::json::parse(m.data);
    if (m.topic == "/aumer/state") {
      EXPECT_TRUE(j["battery"]["voltage_v"].is_null()) << j["battery"];
      continue;
    }
    const auto& stamp = m.topic == "/camera/image" ? j["timestamp"] : j["texts"][0]["timestamp"];
    const std::int64_t stamp_ns =
        stamp["sec"].get<std::int64_t>() * 1'000'000'000 + stamp["nsec"].get<std::int64_t>();
    EXPECT_EQ(static_cast<std::int64_t>(m.log_time_ns) - stamp_ns, 500'000'000) << m.topic;
    ++(m.topic == "/camera/image" ? images : annotations);
  }
  EXPECT_EQ(images, 1);
  EXPECT_EQ(annotations, 1);
  const std::string csv = read_all(dir / "session.csv");
  EXPECT_NE(csv.find(",nan,?,"), std::string::npos) << csv;
}

// GIVEN a session whose spline is followed and then gone (a Stop) WHEN its scenes are read THEN the first
// draws the spline, the next deletes it by id (an entity stays in Foxglove until replaced or deleted: the
// stale spline stayed on the map), and the one after deletes nothing more.
TEST(SessionLog, ASplineNoLongerFollowedIsDeletedFromTheScene) {
  const fs::path dir = fs::path(testing::TempDir()) / "session_log_spline";
  fs::remove_all(dir);
  SessionLog log;
  std::string error;
  ASSERT_TRUE(log.open(dir.string(), error)) << error;
  EngineSnapshot s;
  s.pose_known = true;
  for (const auto& [now_us, following] :
       {std::pair{1'000'000, true}, {1'200'000, false}, {1'400'000, false}}) {
    s.now_us = now_us;
    s.spline_valid = following;
    log.write(s);
  }
  log.close();
  std::vector<McapMessage> messages;
  const fs::path mcap = dir / "session.mcap";
  ASSERT_TRUE(read_mcap_messages(read_all(mcap), mcap.string(), {"/scene"}, messages, error)) << error;
  ASSERT_EQ(messages.size(), 3u);
  std::vector<std::string> drawn, deleted;
  for (const McapMessage& m : messages) {
    const auto j = nlohmann::json::parse(m.data);
    std::string ids, deletions;
    for (const auto& e : j["entities"])
      ids += e["id"].get<std::string>() + " ";
    for (const auto& d : j["deletions"]) {
      EXPECT_EQ(d["type"], 0);  // MATCHING_ID
      deletions += d["id"].get<std::string>() + " ";
    }
    drawn.push_back(ids);
    deleted.push_back(deletions);
  }
  EXPECT_NE(drawn[0].find("spline"), std::string::npos) << drawn[0];
  EXPECT_EQ(deleted[0], "");
  EXPECT_EQ(drawn[1].find("spline"), std::string::npos) << drawn[1];
  EXPECT_EQ(deleted[1], "spline ");
  EXPECT_EQ(deleted[2], "");
}

// A session log with the warnings it gives collected.
struct WarnedLog {
  SessionLog log;
  std::vector<std::string> warnings;
  WarnedLog() {
    log.set_warning_handler([this](const std::string& text) { warnings.push_back(text); });
  }
};

// Operator tryout: a log grows about 2.4 GB an hour (every camera frame), and a full disk was said only when
// the session ended. A write that fails is said at once, during the session, once.
TEST(SessionLog, AWriteThatFailsIsSaidDuringTheSessionOnce) {
  const fs::path dir = fs::path(testing::TempDir()) / "session_log_full_now";
  fs::remove_all(dir);
  fs::create_directories(dir);
  fs::create_symlink("/dev/full", dir / "session.mcap");  // every write: no space left on device
  WarnedLog warned;
  SessionLog& log = warned.log;
  const std::vector<std::string>& warnings = warned.warnings;
  std::string error;
  ASSERT_TRUE(log.open(dir.string(), error)) << error;
  EngineSnapshot s;
  for (int i = 0; i < 300; ++i) {
    s.now_us = 5'000'000 + i * 10'000;
    log.write(s);
  }
  ASSERT_EQ(warnings.size(), 1u) << "before close, and once";
  EXPECT_EQ(warnings[0],
            "session log: " + (dir / "session.mcap").string() +
                ": not all of it could be written (a full disk or a lost device): the log is not "
                "the whole session from here");
  log.close();
  fs::remove_all(dir);
}

// The disk's free space, from the real file system (statvfs) at the log's real rate: a limit of more than any
// disk holds warns once, at the first check (5 s of session time), with the space the test reads itself; a
// limit of zero never.
TEST(SessionLog, ADiskFillingIsSaidOnceWithWhatIsLeft) {
  for (const double limit_s : {1e15, 0.0}) {
    const fs::path dir = fs::path(testing::TempDir()) / "session_log_disk";
    fs::remove_all(dir);
    SessionLog log;
    std::vector<std::pair<std::uint64_t, std::string>> warnings;
    EngineSnapshot s;
    log.set_warning_handler([&](const std::string& text) { warnings.emplace_back(s.now_us, text); });
    SessionLogSettings settings;
    settings.low_disk_warning_s = limit_s;
    std::string error;
    ASSERT_TRUE(log.open(dir.string(), error, settings)) << error;
    for (int i = 0; i < 2000; ++i) {  // 20 s at 100 Hz
      s.now_us = 1'000'000 + i * 10'000;
      log.write(s);
    }
    log.close();
    if (limit_s == 0) {
      EXPECT_TRUE(warnings.empty()) << warnings[0].second;
      continue;
    }
    ASSERT_EQ(warnings.size(), 1u);
    EXPECT_GE(warnings[0].first, 6'000'000u) << "at the first check, 5 s on";
    EXPECT_LE(warnings[0].first, 6'600'000u) << "at the first check, 5 s on";
    const std::string& text = warnings[0].second;
    double free_gb = 0;
    ASSERT_EQ(std::sscanf(text.c_str(), "session log: %lf GB free on ", &free_gb), 1) << text;
    const fs::space_info space = fs::space(dir);
    EXPECT_NEAR(free_gb, space.available / 1e9, 0.05 * space.available / 1e9 + 0.01) << text;
    EXPECT_NE(text.find(" on " + dir.string() + ": about "), std::string::npos) << text;
    EXPECT_NE(text.find(" kB/s (camera.log_every: N keeps every Nth frame"), std::string::npos) << text;
    fs::remove_all(dir);
  }
}

// The warning's levels on the real file system: a limit set to twice what the disk holds at the log's rate
// without images (measured first, in a log of its own) warns at the first check; camera frames then raise
// the rate far past five times, and the second level is said; the rate falling back says nothing more (the
// free space did not come back: review, the warning came again when the rate rose after a lull).
TEST(SessionLog, TheDiskWarningSaysItsSecondLevelWhenTheRateRisesAndNotAgainAfter) {
  const fs::path base = fs::path(testing::TempDir()) / "session_log_levels";
  fs::remove_all(base);
  auto write_rows = [](SessionLog& log, EngineSnapshot& s, double from_s, double to_s, bool frames) {
    cv::Mat noise(240, 320, CV_8UC1);
    for (double t = from_s; t < to_s - 1e-9; t += 0.01) {
      s.now_us = static_cast<std::uint64_t>(std::llround(t * 1e6));
      if (frames) {
        cv::randu(noise, 0, 256);
        s.frame = noise.clone();
        ++s.frame_sequence;
        s.estimate = vision::PoseEstimate{};
      } else {
        s.estimate.reset();
      }
      log.write(s);
    }
  };
  // The rate without images, 1 → 6 s (between two checks, as the log measures it)
  double rows_rate_bps = 0;
  {
    SessionLog log;
    std::string error;
    ASSERT_TRUE(log.open((base / "rate").string(), error)) << error;
    EngineSnapshot s;
    write_rows(log, s, 1.0, 1.01, false);
    const auto size = [&] {
      return fs::file_size(base / "rate" / "session.csv") + fs::file_size(base / "rate" / "session.mcap");
    };
    const auto before = size();
    write_rows(log, s, 1.01, 6.01, false);
    rows_rate_bps = double(size() - before) / 5.0;
    log.close();
  }
  ASSERT_GT(rows_rate_bps, 0);
  const double free_bytes = double(fs::space(base).available);
  SessionLog log;
  std::vector<std::pair<double, std::string>> warnings;
  EngineSnapshot s;
  log.set_warning_handler([&](const std::string& text) { warnings.emplace_back(s.now_us * 1e-6, text); });
  SessionLogSettings settings;
  settings.low_disk_warning_s = 2 * free_bytes / rows_rate_bps;
  std::string error;
  ASSERT_TRUE(log.open((base / "levels").string(), error, settings)) << error;
  write_rows(log, s, 1.0, 6.5, false);    // level 1 at the check at 6 s
  write_rows(log, s, 6.5, 11.5, true);    // level 2 at 11 s (320 × 240 of noise, 100 a second)
  write_rows(log, s, 11.5, 22.0, false);  // the rate back down: nothing more
  log.close();
  ASSERT_EQ(warnings.size(), 2u) << (warnings.empty() ? "" : warnings.back().second);
  EXPECT_NEAR(warnings[0].first, 6.0, 0.02) << warnings[0].second;
  EXPECT_NEAR(warnings[1].first, 11.0, 0.02) << warnings[1].second;
  EXPECT_NE(warnings[0].second.find(" kB/s (camera.log_every"), std::string::npos) << warnings[0].second;
  EXPECT_NE(warnings[1].second.find(" MB/s (camera.log_every"), std::string::npos) << warnings[1].second;
  fs::remove_all(base);
}

// Review: the log's folder removed during the session left the log writing to unlinked files, gone at the
// close, without a word. Said once, at the next check.
TEST(SessionLog, ItsFolderRemovedIsSaidOnce) {
  const fs::path dir = fs::path(testing::TempDir()) / "session_log_removed";
  fs::remove_all(dir);
  WarnedLog warned;
  SessionLog& log = warned.log;
  const std::vector<std::string>& warnings = warned.warnings;
  std::string error;
  ASSERT_TRUE(log.open(dir.string(), error)) << error;
  EngineSnapshot s;
  for (int i = 0; i < 2000; ++i) {  // 20 s; the folder removed at 3 s
    s.now_us = 1'000'000 + i * 10'000;
    if (i == 200) fs::remove_all(dir);
    log.write(s);
  }
  log.close();
  ASSERT_EQ(warnings.size(), 1u);
  EXPECT_EQ(warnings[0], "session log: " + dir.string() + ": " + std::strerror(ENOENT) +
                             " (the folder was removed?): what is logged now is lost when the session ends");
}

// CLI review: on a full disk the console's log was 4 kB of a session and its summary said ok. A log that
// could not be written in full says which file.
TEST(SessionLog, AWriteThatFailsIsReportedNotSilent) {
  for (const char* file : {"session.csv", "session.mcap"}) {
    const fs::path dir = fs::path(testing::TempDir()) / "session_log_full";
    fs::remove_all(dir);
    fs::create_directories(dir);
    fs::create_symlink("/dev/full", dir / file);  // every write: no space left on device
    SessionLog log;
    std::string error;
    ASSERT_TRUE(log.open(dir.string(), error)) << error;
    EngineSnapshot s;
    for (int i = 0; i < 300; ++i) {
      s.now_us = 5'000'000 + i * 10'000;
      log.write(s);
    }
    log.close();
    EXPECT_NE(log.write_error().find((dir / file).string() + ": not all of it could be written"),
              std::string::npos)
        << file << ": " << log.write_error();
    fs::remove_all(dir);
  }
  const fs::path dir = fs::path(testing::TempDir()) / "session_log_fine";
  fs::remove_all(dir);
  SessionLog log;
  std::string error;
  ASSERT_TRUE(log.open(dir.string(), error)) << error;
  log.write(EngineSnapshot{});
  log.close();
  EXPECT_EQ(log.write_error(), "");
}

// 20 frames of the corridor at 30 Hz, MJPEG. Each test writes its own: ctest runs them in parallel processes,
// so one test reading another's file raced it (the truncated-video test found no file, or one half written).
bool write_ceiling_video(const fs::path& video, const vision::CameraIntrinsics& camera) {
  sim::CeilingRenderer renderer(camera, sim::CeilingScene::corridor());
  cv::VideoWriter writer(video.string(), cv::CAP_OPENCV_MJPEG, cv::VideoWriter::fourcc('M', 'J', 'P', 'G'),
                         30, cv::Size(camera.width, camera.height), true);
  if (!writer.isOpened()) return false;
  for (int i = 0; i < 20; ++i) {
    sim::CameraPoseInWorld pose;
    pose.x_m = 0.05 * std::sin(i * 0.3);
    pose.y_m = 0.02 * i;
    pose.yaw_rad = 0.03 * std::cos(i * 0.3);
    cv::Mat bgr;
    cv::cvtColor(renderer.render(pose, sim::SensorEffects::realistic()), bgr, cv::COLOR_GRAY2BGR);
    writer.write(bgr);
  }
  return true;
}

TEST(FileCamera, ReplaysARecordedVideoIntoTheEstimator) {
  const fs::path video = fs::path(testing::TempDir()) / "ceiling.avi";
  const vision::CameraIntrinsics camera;
  ASSERT_TRUE(write_ceiling_video(video, camera));
  hal::CaptureSettings settings;
  settings.rate_hz = 30;
  auto source = hal::make_file_camera(video.string(), camera, settings);
  std::string error;
  ASSERT_TRUE(source->open(error)) << error;
  vision::EstimatorSettings estimator_settings;
  vision::CeilingEstimator estimator(estimator_settings);
  int frames = 0, ok = 0;
  for (std::uint64_t t = 1'000'000; t < 3'000'000 && source->fault().find("end") == std::string::npos;
       t += 10'000) {
    if (auto frame = source->grab(t)) {
      ++frames;
      ok += estimator.estimate(frame->gray).ok;
    }
  }
  EXPECT_EQ(frames, 20);
  EXPECT_GE(ok, 18);
  EXPECT_NE(source->fault().find("end of the recording"), std::string::npos);
}

TEST(FileCamera, TruncatedVideoEndsWithAReasonNotACrash) {
  const fs::path video = fs::path(testing::TempDir()) / "whole.avi";
  const vision::CameraIntrinsics camera;
  ASSERT_TRUE(write_ceiling_video(video, camera));
  const std::string bytes = read_all(video);
  const fs::path cut = fs::path(testing::TempDir()) / "cut.avi";
  std::ofstream(cut, std::ios::binary) << bytes.substr(0, bytes.size() / 3);
  auto source = hal::make_file_camera(cut.string(), camera, {});
  std::string error;
  if (!source->open(error)) {
    EXPECT_NE(error.find("cut.avi"), std::string::npos) << error;
    return;
  }
  int frames = 0;
  for (std::uint64_t t = 1'000'000; t < 3'000'000; t += 10'000)
    frames += source->grab(t).has_value();
  EXPECT_LT(frames, 20);
  EXPECT_NE(source->fault().find("cut.avi"), std::string::npos) << source->fault();
}

// A source that cannot be opened is named, and its fault stays set: the engine reads fault() every step, so a
// recording that never opened read as a healthy camera (tryout: no CAMERA DOWN, and the session "ok").
TEST(FileCamera, BadSourcesAreNamedAndStayFaulted) {
  const vision::CameraIntrinsics camera;
  std::string error;
  auto missing = hal::make_file_camera("/nonexistent/video.avi", camera, {});
  EXPECT_FALSE(missing->open(error));
  EXPECT_NE(error.find("camera file:/nonexistent/video.avi: no such file"), std::string::npos) << error;
  EXPECT_FALSE(missing->grab(1'000'000).has_value());
  EXPECT_EQ(missing->fault(), error);
  const fs::path junk = fs::path(testing::TempDir()) / "junk.avi";
  std::ofstream(junk) << "not a video";
  auto garbage = hal::make_file_camera(junk.string(), camera, {});
  EXPECT_FALSE(garbage->open(error));
  EXPECT_NE(error.find("not a video"), std::string::npos) << error;
  EXPECT_EQ(garbage->fault(), error);
  const fs::path empty = fs::path(testing::TempDir()) / "no_images";
  fs::create_directories(empty);
  auto folder = hal::make_file_camera(empty.string(), camera, {});
  EXPECT_FALSE(folder->open(error));
  EXPECT_NE(error.find("holds no images"), std::string::npos) << error;
  EXPECT_EQ(folder->fault(), error);
  auto device = hal::make_v4l2_camera("/dev/video99", camera, {});
  EXPECT_FALSE(device->open(error));
  EXPECT_NE(error.find("v4l2:/dev/video99 cannot be opened (/dev/video99 does not exist"), std::string::npos)
      << error;
  EXPECT_EQ(device->fault(), error);
  // What the path is, rather than "no such device, or busy" for all (integrator tryout).
  EXPECT_FALSE(hal::make_v4l2_camera("/dev/null", camera, {})->open(error));
  EXPECT_NE(error.find("(/dev/null is a device, but not a V4L2 camera)"), std::string::npos) << error;
  EXPECT_FALSE(hal::make_v4l2_camera(junk.string(), camera, {})->open(error));
  EXPECT_NE(error.find("is a regular file, not a V4L2 camera"), std::string::npos) << error;
  EXPECT_FALSE(hal::make_v4l2_camera(empty.string(), camera, {})->open(error));
  EXPECT_NE(error.find("is a folder, not a V4L2 camera"), std::string::npos) << error;
}

// Integrator tryout: one image file as the camera was opened as a video; a corrupt one printed FFmpeg's
// "Invalid PNG signature" on stderr and read as "end of the recording". It is a recording of one frame, read
// as a folder's images are.
TEST(FileCamera, OneImageIsARecordingOfOneFrame) {
  const vision::CameraIntrinsics camera;
  const fs::path dir = fs::path(testing::TempDir()) / "one_image";
  fs::create_directories(dir);
  const fs::path good = dir / "frame.png", bad = dir / "broken.png";
  ASSERT_TRUE(cv::imwrite(good.string(), cv::Mat(camera.height, camera.width, CV_8UC1, cv::Scalar(90))));
  std::ofstream(bad) << "hello";
  std::string error;
  auto one = hal::make_file_camera(good.string(), camera, {});
  ASSERT_TRUE(one->open(error)) << error;
  const auto frame = one->grab(1'000'000);
  ASSERT_TRUE(frame.has_value());
  EXPECT_EQ(frame->gray.at<unsigned char>(10, 10), 90);
  EXPECT_FALSE(one->grab(2'000'000).has_value());
  EXPECT_NE(one->fault().find("end of the recording"), std::string::npos) << one->fault();
  auto broken = hal::make_file_camera(bad.string(), camera, {});
  ASSERT_TRUE(broken->open(error)) << error;
  EXPECT_FALSE(broken->grab(1'000'000).has_value());
  EXPECT_NE(
      broken->fault().find(bad.string() + ": cannot decode the image (corrupt, or not an image; skipped)"),
      std::string::npos)
      << broken->fault();
  fs::remove_all(dir);
}

// Operator tryout: a recording missing when the console started was never taken up once it appeared. It is
// tried again every second, as a V4L2 camera is.
TEST(FileCamera, AMissingRecordingIsTakenUpOnceItAppears) {
  const vision::CameraIntrinsics camera;
  const fs::path folder = fs::path(testing::TempDir()) / ("later_" + std::to_string(getpid()));
  fs::remove_all(folder);
  auto later = hal::make_file_camera(folder.string(), camera, {});
  std::string error;
  EXPECT_FALSE(later->open(error));
  EXPECT_FALSE(later->grab(1'000'000).has_value());
  fs::create_directories(folder);
  cv::imwrite((folder / "f000.png").string(), cv::Mat(camera.height, camera.width, CV_8U, cv::Scalar(100)));
  EXPECT_FALSE(later->grab(1'500'000).has_value()) << "not before a second has passed";
  EXPECT_FALSE(later->fault().empty());
  const auto frame = later->grab(2'100'000);
  ASSERT_TRUE(frame.has_value()) << later->fault();
  EXPECT_TRUE(later->fault().empty());
  fs::remove_all(folder);
}

// Tryout: a folder of frames of another size ended as "end of the recording", the reason overwritten; a FIFO
// among the images hung the console (opening one blocks until a writer comes). The end names the skips; a
// FIFO is no image.
TEST(FileCamera, SkippedFramesAreCountedAtTheEndAndAFifoIsNoImage) {
  const vision::CameraIntrinsics camera;  // 320 x 240
  const fs::path folder = fs::path(testing::TempDir()) / "frames_400";
  fs::remove_all(folder);
  fs::create_directories(folder);
  for (const char* name : {"a.png", "b.png"})
    cv::imwrite((folder / name).string(), cv::Mat(240, 400, CV_8U, cv::Scalar(128)));
  auto source = hal::make_file_camera(folder.string(), camera, {});
  std::string error;
  ASSERT_TRUE(source->open(error)) << error;
  for (std::uint64_t t = 1'000'000; t < 2'000'000; t += 10'000)
    EXPECT_FALSE(source->grab(t).has_value());
  EXPECT_NE(source->fault().find("end of the recording (2 of 2 frames skipped; the last: " +
                                 (folder / "b.png").string() + ": frame is 400x240, the camera is 320x240"),
            std::string::npos)
      << source->fault();
  EXPECT_NE(source->fault().find("camera.width and camera.height"), std::string::npos) << source->fault();
  const fs::path with_fifo = fs::path(testing::TempDir()) / "frames_fifo";
  fs::remove_all(with_fifo);
  fs::create_directories(with_fifo);
  cv::imwrite((with_fifo / "a.png").string(), cv::Mat(240, 320, CV_8U, cv::Scalar(128)));
  ASSERT_EQ(mkfifo((with_fifo / "b.png").c_str(), 0600), 0);
  auto folder_source = hal::make_file_camera(with_fifo.string(), camera, {});
  ASSERT_TRUE(folder_source->open(error)) << error;
  int frames = 0;
  for (std::uint64_t t = 1'000'000; t < 2'000'000; t += 10'000)
    frames += folder_source->grab(t).has_value();
  EXPECT_EQ(frames, 1) << "the one image, and the FIFO never opened";
  std::string fifo_error;
  EXPECT_FALSE(hal::make_file_camera((with_fifo / "b.png").string(), camera, {})->open(fifo_error));
  EXPECT_NE(fifo_error.find("is not a regular file"), std::string::npos) << fifo_error;
}

// Integrator tryout: a truncated PNG in a frame folder made libpng print "libpng error: Read Error" on
// stderr, one line a frame (294 in 10 s), beside the one camera event. Cut-short PNGs and JPEGs are named and
// skipped before the decoder sees them; whole ones play.
TEST(FileCamera, TruncatedImagesAreNamedAndSkippedWithoutTheDecodersNoise) {
  const vision::CameraIntrinsics camera;  // 320 x 240
  const fs::path folder = fs::path(testing::TempDir()) / "frames_truncated";
  fs::remove_all(folder);
  fs::create_directories(folder);
  cv::Mat gray(240, 320, CV_8U);
  cv::randu(gray, 0, 255);
  std::vector<unsigned char> png, jpeg;
  cv::imencode(".png", gray, png);
  cv::imencode(".jpg", gray, jpeg);
  auto write = [&](const char* name, const std::vector<unsigned char>& bytes, std::size_t size) {
    std::ofstream(folder / name, std::ios::binary).write(reinterpret_cast<const char*>(bytes.data()), size);
  };
  write("a.png", png, png.size());
  write("b.png", png, png.size() / 2);
  write("c.jpg", jpeg, jpeg.size() / 2);
  write("d.jpg", jpeg, jpeg.size());
  // Whole files with bytes after their end (a newline, padding, a metadata trailer) are no truncation: the
  // decoder takes them, and so they play (review).
  write("e.png", png, png.size());
  std::ofstream(folder / "e.png", std::ios::binary | std::ios::app) << "trailing text after IEND\n";
  write("f.jpg", jpeg, jpeg.size());
  std::ofstream(folder / "f.jpg", std::ios::binary | std::ios::app) << std::string(64, '\xFF') << "\n";
  // A trailer holding a start-of-scan's bytes after the end (a vendor block) is still whole; a file cut in
  // its image data after an EXIF thumbnail (a whole JPEG of its own inside APP1) is still cut (review).
  write("g.jpg", jpeg, jpeg.size());
  std::ofstream(folder / "g.jpg", std::ios::binary | std::ios::app)
      << std::string("\xFF\xDA\x00\x0C vendor", 12);
  std::vector<unsigned char> thumbnail;
  cv::imencode(".jpg", cv::Mat(16, 16, CV_8U, cv::Scalar(90)), thumbnail);
  std::vector<unsigned char> with_exif = {0xFF, 0xD8, 0xFF, 0xE1};
  const std::size_t app1_length = 2 + 6 + thumbnail.size();
  with_exif.push_back(static_cast<unsigned char>(app1_length >> 8));
  with_exif.push_back(static_cast<unsigned char>(app1_length & 0xFF));
  for (char c : std::string("Exif\0\0", 6))
    with_exif.push_back(static_cast<unsigned char>(c));
  with_exif.insert(with_exif.end(), thumbnail.begin(), thumbnail.end());
  with_exif.insert(with_exif.end(), jpeg.begin() + 2, jpeg.end());
  write("h.jpg", with_exif, with_exif.size() - jpeg.size() / 2);
  // An empty file: a frame just created, before its writer's first byte (a CLI audit: the decoder's
  // assertion aborted the console).
  write("i.png", png, 0);
  auto source = hal::make_file_camera(folder.string(), camera, {});
  std::string error;
  ASSERT_TRUE(source->open(error)) << error;
  testing::internal::CaptureStderr();
  int frames = 0;
  std::vector<std::string> faults;
  for (std::uint64_t t = 1'000'000; t < 1'400'000; t += 10'000) {
    frames += source->grab(t).has_value();
    if (!source->fault().empty() && (faults.empty() || faults.back() != source->fault()))
      faults.push_back(source->fault());
  }
  const std::string noise = testing::internal::GetCapturedStderr();
  EXPECT_EQ(frames, 5) << "a.png, d.jpg, e.png, f.jpg and g.jpg";
  EXPECT_EQ(noise, "") << "nothing from the decoders";
  ASSERT_GE(faults.size(), 2u);
  EXPECT_NE(faults[0].find("b.png: the PNG is truncated (its IEND chunk is missing)"), std::string::npos)
      << faults[0];
  EXPECT_NE(faults[1].find("c.jpg: the JPEG is truncated"), std::string::npos) << faults[1];
  ASSERT_GE(faults.size(), 3u);
  EXPECT_NE(faults[2].find("h.jpg: the JPEG is truncated"), std::string::npos) << faults[2];
  ASSERT_GE(faults.size(), 4u);
  EXPECT_NE(faults[3].find("i.png: an empty file (skipped)"), std::string::npos) << faults[3];
}

// A folder of a 12-bit camera's frames in 16-bit PNGs plays as the 8-bit frames would (they were cut to their
// high byte, 0–15 of 255, and refused: review).
TEST(FileCamera, TwelveBitFramesInSixteenBitFilesPlayAtTheirBits) {
  const vision::CameraIntrinsics camera;  // 320 x 240
  const fs::path folder = fs::path(testing::TempDir()) / "frames_twelve_bits";
  fs::remove_all(folder);
  fs::create_directories(folder);
  sim::CameraPoseInWorld pose;
  pose.x_m = 0.1;
  const cv::Mat gray =
      sim::render_ceiling(camera, pose, sim::CeilingScene::corridor(), sim::SensorEffects::realistic());
  cv::Mat twelve_bits;
  gray.convertTo(twelve_bits, CV_16U, 16.0);
  ASSERT_TRUE(cv::imwrite((folder / "a.png").string(), twelve_bits));
  auto source = hal::make_file_camera(folder.string(), camera, {});
  std::string error;
  ASSERT_TRUE(source->open(error)) << error;
  std::optional<hal::CameraFrame> frame;
  for (std::uint64_t t = 1'000'000; t < 1'400'000 && !frame; t += 10'000)
    frame = source->grab(t);
  ASSERT_TRUE(frame) << source->fault();
  ASSERT_EQ(frame->gray.type(), CV_8U);
  EXPECT_EQ(cv::norm(frame->gray, gray, cv::NORM_INF), 0.0) << "the 8-bit frame, exactly";
}

// The reference reader: tests/node/mcap_check.js runs @mcap/core (installed by tools/install-deps into the
// npm cache) on a file and prints one JSON line.
std::string shell_output(const std::string& command, int& status) {
  FILE* pipe = ::popen(command.c_str(), "r");
  std::string out;
  char buffer[4096];
  for (std::size_t n; (n = std::fread(buffer, 1, sizeof buffer, pipe)) > 0;)
    out.append(buffer, n);
  status = ::pclose(pipe);
  return out;
}

bool have_node() {
  int status = 0;
  shell_output("command -v node >/dev/null 2>&1", status);
  return status == 0;
}

nlohmann::json reference_read(const fs::path& file, bool stream = false) {
  int status = 0;
  const std::string out = shell_output("NODE_PATH=" AUMER_NPM_DIR "/node_modules node " AUMER_SOURCE_DIR
                                       "/tests/node/mcap_check.js " +
                                           std::string(stream ? "--stream " : "") + file.string() + " 2>&1",
                                       status);
  EXPECT_EQ(status, 0) << out << "(tools/install-deps installs @mcap/core into " AUMER_NPM_DIR ")";
  try {
    return nlohmann::json::parse(out);
  } catch (const nlohmann::json::exception&) {
    ADD_FAILURE() << "mcap_check.js printed: " << out;
    return nlohmann::json::object();
  }
}

TEST(McapReference, TheWritersFileOpensIndexedWithValidCrcs) {
  if (!have_node()) GTEST_SKIP() << "node is not installed (tools/install-deps installs nodejs)";
  const fs::path path = fs::path(testing::TempDir()) / "indexed.mcap";
  {
    McapWriter writer;
    std::string error;
    ASSERT_TRUE(writer.open(path.string(), error)) << error;
    const auto a = writer.add_channel("/a", "Test", R"({"type":"object"})");
    const auto b = writer.add_channel("/b", "Test", R"({"type":"object"})");  // the same schema, shared
    for (int i = 0; i < 30; ++i) {
      writer.write(i % 3 ? a : b, 1'000'000'000ull + i * 100'000'000ull,
                   "{\"i\": " + std::to_string(i) + "}");
      if (i % 10 == 9) writer.flush_chunk();
    }
    writer.close();
  }
  const nlohmann::json r = reference_read(path);
  EXPECT_TRUE(r.value("indexed", false)) << r.dump();
  EXPECT_TRUE(r.value("crcs_ok", false)) << r.dump();
  EXPECT_TRUE(r.value("data_crc_ok", false)) << r.dump();
  EXPECT_TRUE(r.value("in_order", false)) << r.dump();
  EXPECT_EQ(r.value("chunks", 0), 3);
  EXPECT_EQ(r.value("library", ""), std::string("aumer ") + aumer::app::version());
  EXPECT_EQ(r.value("statistics_messages", 0), 30);
  EXPECT_EQ(r["topics"]["/a"]["messages"], 20);
  EXPECT_EQ(r["topics"]["/b"]["messages"], 10);
  EXPECT_TRUE(r["errors"].empty()) << r.dump();
  // One flipped byte inside the second chunk's messages: the reference reader refuses it.
  std::string bytes = read_all(path);
  const auto at = bytes.find("{\"i\": 15}");
  ASSERT_NE(at, std::string::npos);
  bytes[at + 6] = '6';
  const fs::path bad = fs::path(testing::TempDir()) / "flipped.mcap";
  std::ofstream(bad, std::ios::binary) << bytes;
  const nlohmann::json flipped = reference_read(bad);
  ASSERT_FALSE(flipped["errors"].empty()) << flipped.dump();
  EXPECT_NE(flipped["errors"][0].get<std::string>().find("CRC"), std::string::npos) << flipped.dump();
}

// A headless session on the simulated clock, read by the reference reader: indexed, CRCs valid, every channel
// with its schema (the foxglove.* ones exactly as @foxglove/schemas publishes them, and every message valid
// against it), log times in order; cut short, it still reads up to its last complete chunk.
TEST(McapReference, AHeadlessSessionsLogOpensIndexedInFoxglovesSchemas) {
  if (!have_node()) GTEST_SKIP() << "node is not installed (tools/install-deps installs nodejs)";
  const fs::path dir = fs::path(testing::TempDir()) / "reference_session";
  fs::remove_all(dir);
  int status = 0;
  const std::string summary =
      shell_output(std::string(AUMER_BINARY) + " console --headless --clock sim --auto --duration 20 --log " +
                       dir.string() + " 2>/dev/null",
                   status);
  ASSERT_EQ(status, 0) << summary;
  const nlohmann::json r = reference_read(dir / "session.mcap");
  EXPECT_TRUE(r.value("indexed", false)) << r.dump();
  EXPECT_TRUE(r.value("crcs_ok", false));
  EXPECT_TRUE(r.value("data_crc_ok", false));
  EXPECT_TRUE(r.value("in_order", false));
  EXPECT_TRUE(r["errors"].empty()) << r["errors"].dump();
  const std::map<std::string, std::string> expected = {{"/aumer/state", "aumer.State"},
                                                       {"/camera/image", "foxglove.CompressedImage"},
                                                       {"/camera/annotations", "foxglove.ImageAnnotations"},
                                                       {"/pose/estimated", "foxglove.PoseInFrame"},
                                                       {"/pose/true", "foxglove.PoseInFrame"},
                                                       {"/tf", "foxglove.FrameTransform"},
                                                       {"/scene", "foxglove.SceneUpdate"},
                                                       {"/log", "foxglove.Log"}};
  for (const auto& [topic, schema] : expected) {
    EXPECT_EQ(r["channels"].value(topic, ""), schema) << topic;
    EXPECT_GT(r["topics"][topic].value("messages", 0), 0) << topic;
  }
  // 20 s at 100 Hz; a frame at the camera's 30 Hz once the camera runs.
  EXPECT_GE(r["topics"]["/aumer/state"].value("messages", 0), 1900);
  EXPECT_GE(r["topics"]["/camera/image"].value("messages", 0), 500);
  EXPECT_TRUE(r["topics"]["/log"]["first"]["message"].is_string()) << r["topics"]["/log"];

  // The layout in assets/ draws what the log holds: every topic it names is a channel, and each plotted field
  // of the state channel is in its last message.
  const nlohmann::json layout =
      nlohmann::json::parse(read_all(fs::path(AUMER_SOURCE_DIR) / "assets/foxglove/aumer-layout.json"));
  const nlohmann::json& panels = layout["configById"];
  EXPECT_TRUE(r["channels"].contains(panels["Image!camera"]["imageMode"]["imageTopic"].get<std::string>()));
  for (const auto& [topic, _] : panels["Image!camera"]["imageMode"]["annotations"].items())
    EXPECT_TRUE(r["channels"].contains(topic)) << topic;
  for (const auto& [topic, _] : panels["3D!map"]["topics"].items())
    EXPECT_TRUE(r["channels"].contains(topic)) << topic;
  EXPECT_TRUE(r["channels"].contains(panels["RosOut!log"]["topicToRender"].get<std::string>()));
  int plotted = 0;
  for (const auto& [id, panel] : panels.items()) {
    if (id.rfind("Plot!", 0) != 0) continue;
    for (const auto& path : panel["paths"]) {
      const std::string value = path["value"];
      const std::string topic = value.substr(0, value.find('.'));
      EXPECT_TRUE(r["channels"].contains(topic)) << value;
      if (topic != "/aumer/state") continue;
      nlohmann::json field = r["topics"][topic]["last"];
      std::stringstream fields(value.substr(topic.size() + 1));
      for (std::string key; std::getline(fields, key, '.');)
        field = field.is_object() && field.contains(key) ? field[key] : nlohmann::json();
      EXPECT_TRUE(field.is_number()) << value;
      ++plotted;
    }
  }
  EXPECT_GE(plotted, 6);

  const std::string bytes = read_all(dir / "session.mcap");
  const fs::path cut = dir / "cut.mcap";
  std::ofstream(cut, std::ios::binary) << bytes.substr(0, bytes.size() * 2 / 3);
  const nlohmann::json c = reference_read(cut, /*stream=*/true);
  EXPECT_TRUE(c["errors"].empty()) << c["errors"].dump();
  EXPECT_FALSE(c.value("complete", true));
  EXPECT_GT(c["topics"]["/aumer/state"].value("messages", 0), 1000);
  EXPECT_LT(c["topics"]["/aumer/state"].value("messages", 0),
            r["topics"]["/aumer/state"].value("messages", 0));
}

// Replay (camera.source: mcap:FILE): the engine re-runs on a session log's images. Logged as PNG, the replay
// sees the very frames and gets the same estimate at every frame; logged as JPEG (the default), its
// estimates differ slightly, which shows the frames come from the log and not from the simulated camera.
std::vector<nlohmann::json> vision_rows(const fs::path& mcap) {
  std::vector<McapMessage> messages;
  std::string error;
  EXPECT_TRUE(read_mcap_messages(read_all(mcap), mcap.string(), {"/aumer/vision"}, messages, error)) << error;
  std::vector<nlohmann::json> rows;
  for (const McapMessage& m : messages)
    rows.push_back(nlohmann::json::parse(m.data));
  return rows;
}

int run_console(const std::string& config_text, const fs::path& dir, std::string& err) {
  fs::remove_all(dir);
  fs::create_directories(dir);
  const fs::path config = dir / "config.yaml";
  std::ofstream(config) << config_text;
  int status = 0;
  err = shell_output(std::string(AUMER_BINARY) +
                         " console --headless --clock sim --auto --duration 10 --config " + config.string() +
                         " --log " + (dir / "log").string() + " 2>&1 >/dev/null",
                     status);
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

TEST(Replay, ALoggedRunReplayedGivesTheSameEstimates) {
  const fs::path root = fs::path(testing::TempDir()) / "replay";
  std::string err;
  ASSERT_EQ(run_console("camera:\n  log_png: true\n", root / "png", err), 0) << err;
  ASSERT_EQ(run_console("camera:\n  source: mcap:" + (root / "png/log/session.mcap").string() + "\n",
                        root / "png_replay", err),
            0)
      << err;
  EXPECT_NE(err.find("camera mcap:"), std::string::npos) << err;
  const auto logged = vision_rows(root / "png/log/session.mcap");
  const auto replayed = vision_rows(root / "png_replay/log/session.mcap");
  ASSERT_GE(logged.size(), 280u);  // 10 s at 30 Hz
  ASSERT_EQ(replayed.size(), logged.size());
  int ok = 0;
  for (std::size_t i = 0; i < logged.size(); ++i) {
    ASSERT_EQ(replayed[i]["ok"], logged[i]["ok"]) << i;
    EXPECT_EQ(replayed[i]["capture_us"], logged[i]["capture_us"]) << i;
    if (!logged[i]["ok"].get<bool>()) continue;
    ++ok;
    EXPECT_EQ(replayed[i]["heading_deg"], logged[i]["heading_deg"]) << i;
    EXPECT_EQ(replayed[i]["lateral_m"], logged[i]["lateral_m"]) << i;
  }
  EXPECT_GE(ok, 270);

  ASSERT_EQ(run_console("{}\n", root / "jpeg", err), 0) << err;
  ASSERT_EQ(run_console("camera:\n  source: mcap:" + (root / "jpeg/log/session.mcap").string() + "\n",
                        root / "jpeg_replay", err),
            0)
      << err;
  const auto jpeg = vision_rows(root / "jpeg/log/session.mcap");
  const auto jpeg_replayed = vision_rows(root / "jpeg_replay/log/session.mcap");
  ASSERT_EQ(jpeg_replayed.size(), jpeg.size());
  int differ = 0;
  for (std::size_t i = 0; i < jpeg.size(); ++i) {
    if (!jpeg[i]["ok"].get<bool>() || !jpeg_replayed[i]["ok"].get<bool>()) continue;
    const double lateral_m =
        std::abs(jpeg_replayed[i]["lateral_m"].get<double>() - jpeg[i]["lateral_m"].get<double>());
    const double heading_deg =
        std::abs(jpeg_replayed[i]["heading_deg"].get<double>() - jpeg[i]["heading_deg"].get<double>());
    differ += lateral_m > 0 || heading_deg > 0;
    EXPECT_LT(lateral_m, 0.003) << i;
    EXPECT_LT(heading_deg, 0.1) << i;
  }
  EXPECT_GT(differ, 0);
}

// Operator tryout: replayed in the window (the real clock, whose origin is the computer's uptime) the whole
// log played in 3.6 s, one frame a step, its frames 1559 s old. On the real clock the frames keep their
// logged intervals from the first, and their capture stamps move with them.
TEST(Replay, OnTheRealClockTheFramesKeepTheirIntervalsFromTheFirst) {
  const fs::path root = fs::path(testing::TempDir()) / "replay_clock";
  std::string err;
  ASSERT_EQ(run_console("{}\n", root / "log", err), 0) << err;
  const auto logged = vision_rows(root / "log/log/session.mcap");
  ASSERT_GE(logged.size(), 3u);
  auto camera = make_mcap_camera((root / "log/log/session.mcap").string(), vision::CameraIntrinsics{},
                                 /*from_first_frame=*/true);
  ASSERT_TRUE(camera->open(err)) << err;
  const std::uint64_t origin_us = 3'600'000'000'000ull;  // 1000 hours of uptime: the real clock's origin
  const auto first = camera->grab(origin_us);
  ASSERT_TRUE(first);
  const std::uint64_t step0 = logged[0]["step_us"], step1 = logged[1]["step_us"];
  EXPECT_EQ(origin_us - first->capture_us, step0 - logged[0]["capture_us"].get<std::uint64_t>())
      << "the frame's age as logged";
  EXPECT_FALSE(camera->grab(origin_us + (step1 - step0) - 1)) << "the next frame is not due yet";
  const auto second = camera->grab(origin_us + (step1 - step0));
  ASSERT_TRUE(second);
  EXPECT_EQ(second->capture_us - first->capture_us,
            logged[1]["capture_us"].get<std::uint64_t>() - logged[0]["capture_us"].get<std::uint64_t>());
  // At its end a whole log says so; one cut short (a crash, a power loss) says that it is, and where
  // (researcher tryout: it replayed as a shorter session, "end of the recording" only).
  const auto played_out = [&](const fs::path& mcap) {
    auto c = make_mcap_camera(mcap.string(), vision::CameraIntrinsics{}, /*from_first_frame=*/true);
    std::string error;
    EXPECT_TRUE(c->open(error)) << error;
    int frames = 0;
    for (std::uint64_t t = origin_us; c->fault().empty() && frames < 10000; t += 100'000)
      frames += bool(c->grab(t));
    return std::make_pair(frames, c->fault());
  };
  const auto [whole_frames, whole_end] = played_out(root / "log/log/session.mcap");
  EXPECT_EQ(whole_frames, int(logged.size()));
  EXPECT_EQ(whole_end.find("cut short"), std::string::npos) << whole_end;
  const std::string bytes = read_all(root / "log/log/session.mcap");
  std::ofstream(root / "cut.mcap", std::ios::binary) << bytes.substr(0, bytes.size() / 2);
  const auto [cut_frames, cut_end] = played_out(root / "cut.mcap");
  EXPECT_GT(cut_frames, 0);
  EXPECT_LT(cut_frames, whole_frames);
  EXPECT_NE(cut_end.find("end of the recording (the log is cut short at byte "), std::string::npos)
      << cut_end;
  // Cut before its first chunk of images, it says that, not "a log of an older aumer?" (a CLI audit)
  for (std::size_t keep = 2000; keep < bytes.size(); keep *= 2) {
    std::ofstream(root / "cut.mcap", std::ios::binary) << bytes.substr(0, keep);
    auto early = make_mcap_camera((root / "cut.mcap").string(), vision::CameraIntrinsics{}, true);
    std::string error;
    if (early->open(error)) break;  // from here on a chunk of frames is whole
    EXPECT_NE(error.find(": cut short at byte "), std::string::npos) << keep << " bytes: " << error;
    EXPECT_EQ(error.find("older aumer"), std::string::npos) << error;
  }
}

// Operator tryout: a log recorded on the real clock (its steps are the computer's uptime) replayed headless
// on the simulated clock, which starts at 0, had every frame due hours later: no frame, and "ok". It is
// aligned on its first frame, and every logged frame is replayed.
TEST(Replay, ARealClockLogReplayedOnTheSimulatedClockPlaysFromItsFirstFrame) {
  const fs::path root = fs::path(testing::TempDir()) / "replay_real";
  fs::remove_all(root);
  fs::create_directories(root);
  int status = 0;
  const std::string recorded =
      shell_output(std::string(AUMER_BINARY) + " console --headless --duration 2.5 --log " +
                       (root / "rec").string() + " 2>&1 >/dev/null",
                   status);
  ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << recorded;
  const auto logged = vision_rows(root / "rec/session.mcap");
  ASSERT_GE(logged.size(), 10u);
  ASSERT_GT(logged[0]["step_us"].get<std::uint64_t>(), 60'000'000u) << "a real-clock log: steps are uptime";
  std::string err;
  ASSERT_EQ(run_console("camera:\n  source: mcap:" + (root / "rec/session.mcap").string() + "\n",
                        root / "replay", err),
            0)
      << err;
  const auto replayed = vision_rows(root / "replay/log/session.mcap");
  EXPECT_EQ(replayed.size(), logged.size()) << err;
  // The pose filter takes the frames as it took them live (review: capture stamps put before the replay's
  // origin wrapped below zero, and no frame was taken after the first).
  const auto accepted = [](const std::vector<nlohmann::json>& rows) {
    int n = 0;
    for (const auto& row : rows)
      n += row["accepted"].get<bool>();
    return n;
  };
  EXPECT_GE(accepted(logged), int(logged.size()) - 2);
  EXPECT_GE(accepted(replayed), accepted(logged) - 2);
  for (const auto& row : replayed) {
    EXPECT_LE(row["capture_us"].get<std::uint64_t>(), row["step_us"].get<std::uint64_t>()) << row;
    EXPECT_LT(row["step_us"].get<std::uint64_t>(), 60'000'000u)
        << "a replay from the simulated clock's origin";
  }
}

TEST(Replay, AMissingOrForeignLogIsOneLineNamingTheFile) {
  const fs::path root = fs::path(testing::TempDir()) / "replay_bad";
  std::string err;
  EXPECT_NE(run_console("camera:\n  source: mcap:/nonexistent/session.mcap\n", root / "missing", err), 0);
  EXPECT_NE(err.find("camera mcap:/nonexistent/session.mcap: "), std::string::npos) << err;
  EXPECT_NE(err.find("(camera.source in "), std::string::npos) << "the key to change: " << err;
  EXPECT_EQ(std::count(err.begin(), err.end(), '\n'), 1) << err;
  const fs::path text = root / "not.mcap";
  std::ofstream(text) << "not an mcap file";
  EXPECT_NE(run_console("camera:\n  source: mcap:" + text.string() + "\n", root / "foreign", err), 0);
  EXPECT_NE(err.find("not.mcap: not an MCAP file"), std::string::npos) << err;
}

// The live view: `aumer console --foxglove PORT` (started by tests/node/ws_check.js on a free port) with the
// reference client, @foxglove/ws-protocol: the protocol's handshake, the log's channels advertised with their
// schemas, and image, pose and annotation messages received in time order, while a second client that never
// reads its socket is connected too; a client that does not ask for foxglove.websocket.v1 is refused.
TEST(LiveView, TheReferenceClientSubscribesAndReceivesImagesAndPoses) {
  if (!have_node()) GTEST_SKIP() << "node is not installed (tools/install-deps installs nodejs)";
  int status = 0;
  const std::string out = shell_output("NODE_PATH=" AUMER_NPM_DIR "/node_modules node " AUMER_SOURCE_DIR
                                       "/tests/node/ws_check.js " AUMER_BINARY
                                       " console --headless --clock sim --auto --duration 600 2>&1",
                                       status);
  ASSERT_EQ(status, 0) << out;
  const nlohmann::json r = nlohmann::json::parse(out, nullptr, false);
  ASSERT_TRUE(r.is_object()) << out;
  EXPECT_TRUE(r["errors"].empty()) << r["errors"].dump();
  EXPECT_EQ(r["server"].value("op", ""), "serverInfo");
  EXPECT_TRUE(r["server"]["capabilities"].empty()) << "clients only watch: no clientPublish";
  EXPECT_EQ(r["channels"]["/camera/image"].value("schemaName", ""), "foxglove.CompressedImage");
  EXPECT_EQ(r["channels"]["/pose/estimated"].value("schemaName", ""), "foxglove.PoseInFrame");
  EXPECT_EQ(r["channels"]["/scene"].value("schemaEncoding", ""), "jsonschema");
  for (const char* topic : {"/camera/image", "/pose/estimated", "/camera/annotations"}) {
    EXPECT_GE(r["received"][topic].value("messages", 0), 5) << topic;
    EXPECT_TRUE(r["received"][topic].value("in_order", false)) << topic;
  }
  EXPECT_EQ(r["received"]["/camera/image"]["first"].value("format", ""), "jpeg");
  EXPECT_TRUE(r.value("plain_refused", false));
  EXPECT_EQ(r.value("exit_code", -1), 0) << r.value("summary", "");
  const auto summary = nlohmann::json::parse(r.value("summary", ""), nullptr, false);
  ASSERT_TRUE(summary.is_object()) << r.value("summary", "");
  EXPECT_TRUE(summary.contains("live_messages_dropped"));
}

}  // namespace
}  // namespace aumer::app
