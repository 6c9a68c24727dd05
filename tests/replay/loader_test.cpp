// The INTERACTION loader on the real recordings (counts and a known track, looked up with
// zcat) and on small malformed files.
#include <gtest/gtest.h>

#include <string>

#include "clearcert/replay/sessions.hpp"
#include "clearcert/replay/tracks.hpp"
#include "test_data.hpp"

namespace clearcert::replay {
namespace {

using testing::interaction_dir;
using testing::TempDir;

const std::string kHeader =
    "track_id,frame_id,timestamp_ms,agent_type,x,y,vx,vy,psi_rad,length,width\n";

TEST(Loader, RealRecordingCountsAndKnownTrack) {
  CLEARCERT_SKIP_WITHOUT_RECORDINGS();
  // zcat .../DR_USA_Roundabout_FT/vehicle_tracks_001.csv.gz: 17999 rows, 134 tracks, track 7
  // has 111 rows, frame 100 = "7,100,10000,car,1030.134,1011.028,-6.574,1.508,2.916,4.54,1.92".
  const Recording rec =
      load_recording(interaction_dir() / "DR_USA_Roundabout_FT" / "vehicle_tracks_001.csv.gz");
  EXPECT_EQ(rec.site, "DR_USA_Roundabout_FT");
  EXPECT_EQ(rec.id(), "DR_USA_Roundabout_FT/vehicle_tracks_001.csv.gz");
  EXPECT_EQ(rec.rows, 17999u);
  EXPECT_EQ(rec.tracks.size(), 134u);
  EXPECT_EQ(rec.first_frame, 1);
  EXPECT_EQ(rec.last_frame, 3008);
  const Track* t = rec.find(7);
  ASSERT_NE(t, nullptr);
  EXPECT_EQ(t->states.size(), 111u);
  EXPECT_EQ(t->agent_type, "car");
  EXPECT_DOUBLE_EQ(t->box.length, 4.54);
  EXPECT_DOUBLE_EQ(t->box.width, 1.92);
  const TrackState* s = t->at_frame(100);
  ASSERT_NE(s, nullptr);
  EXPECT_DOUBLE_EQ(s->time, 10.0);
  EXPECT_DOUBLE_EQ(s->pose.x, 1030.134);
  EXPECT_DOUBLE_EQ(s->pose.y, 1011.028);
  EXPECT_DOUBLE_EQ(s->vx, -6.574);
  EXPECT_DOUBLE_EQ(s->vy, 1.508);
  EXPECT_DOUBLE_EQ(s->pose.yaw, 2.916);
  EXPECT_EQ(t->states.back().frame, 182);
  EXPECT_DOUBLE_EQ(t->states.back().pose.x, 964.554);
  // Frame index: track 7 is present at frame 100.
  bool found = false;
  for (auto i : rec.present(100)) found |= rec.tracks[i].id == 7;
  EXPECT_TRUE(found);
  // 3008 frames = 300.8 s: ten complete 30 s sessions.
  const auto sessions = split_recording(rec, {});
  ASSERT_EQ(sessions.size(), 10u);
  EXPECT_EQ(sessions[3].id, "DR_USA_Roundabout_FT/vehicle_tracks_001.csv.gz#3");
  EXPECT_EQ(sessions[3].first_frame, 901);
  EXPECT_EQ(sessions[3].last_frame, 1200);
}

TEST(Loader, CrlfFileWithoutFinalNewline) {
  CLEARCERT_SKIP_WITHOUT_RECORDINGS();
  // zcat .../DR_USA_Intersection_EP1/vehicle_tracks_005.csv.gz: CRLF, 35659 rows, 114 tracks,
  // the last line has no line break.
  const Recording rec =
      load_recording(interaction_dir() / "DR_USA_Intersection_EP1" / "vehicle_tracks_005.csv.gz");
  EXPECT_EQ(rec.rows, 35659u);
  EXPECT_EQ(rec.tracks.size(), 114u);
  EXPECT_EQ(rec.skipped_tracks, 0u);
}

TEST(Loader, PlainAndGzipReadAlikeAndColumnsByName) {
  TempDir dir;
  // Columns in another order plus an extra column.
  const std::string text =
      "frame_id,track_id,extra,timestamp_ms,agent_type,x,y,vx,vy,psi_rad,length,width\n"
      "1,5,z,100,car,1.5,2.5,1,0,0.1,4,2\n"
      "2,5,z,200,car,1.6,2.5,1,0,0.1,4,2\n";
  const Recording a = load_recording(dir.write("S/a.csv", text));
  const Recording b = load_recording(dir.write("S/b.csv.gz", text, true));
  ASSERT_EQ(a.tracks.size(), 1u);
  ASSERT_EQ(b.tracks.size(), 1u);
  EXPECT_EQ(a.tracks[0].id, 5);
  EXPECT_EQ(b.tracks[0].states.size(), 2u);
  EXPECT_DOUBLE_EQ(b.tracks[0].states[1].pose.x, 1.6);
  EXPECT_EQ(a.site, "S");
}

struct BadCase {
  const char* name;
  std::string body;  // rows after the header (line 2 onwards)
  std::size_t bad_line;
  const char* field;
};

class BadRows : public ::testing::TestWithParam<BadCase> {};

TEST_P(BadRows, StopWithFileLineAndFieldOrSkipTheTrack) {
  const BadCase& c = GetParam();
  TempDir dir;
  const std::string good = "9,1,100,car,0,0,0,0,0,4,2\n9,2,200,car,0,0,0,0,0,4,2\n";
  const auto file = dir.write("S/bad.csv", kHeader + c.body + good);
  try {
    load_recording(file);
    FAIL() << "no error for " << c.name;
  } catch (const TrackFileError& e) {
    EXPECT_EQ(e.file(), file.string());
    EXPECT_EQ(e.line(), c.bad_line);
    EXPECT_EQ(e.field(), c.field);
    EXPECT_NE(std::string(e.what()).find(file.string() + ":" + std::to_string(c.bad_line)),
              std::string::npos)
        << e.what();
  }
  const Recording rec = load_recording(file, {.skip_bad_tracks = true});
  EXPECT_EQ(rec.skipped_tracks, 1u);
  ASSERT_EQ(rec.tracks.size(), 1u);  // the good track 9 survives
  EXPECT_EQ(rec.tracks[0].id, 9);
  EXPECT_EQ(rec.rows, 2u);
  EXPECT_EQ(rec.skipped_rows, 2u);  // every row of the bad track, before and after the bad one
}

INSTANTIATE_TEST_SUITE_P(
    Malformed, BadRows,
    ::testing::Values(
        BadCase{"non-numeric", "1,1,100,car,abc,0,0,0,0,4,2\n1,2,200,car,0,0,0,0,0,4,2\n", 2, "x"},
        BadCase{"nan", "1,1,100,car,0,0,0,0,0,4,2\n1,2,200,car,0,nan,0,0,0,4,2\n", 3, "y"},
        BadCase{"inf", "1,1,100,car,0,0,inf,0,0,4,2\n1,2,200,car,0,0,0,0,0,4,2\n", 2, "vx"},
        BadCase{"zero length", "1,1,100,car,0,0,0,0,0,0,2\n1,2,200,car,0,0,0,0,0,4,2\n", 2,
                "length"},
        BadCase{"negative width", "1,1,100,car,0,0,0,0,0,4,2\n1,2,200,car,0,0,0,0,0,4,-1\n", 3,
                "width"},
        BadCase{"x beyond 1e9 m", "1,1,100,car,-2e9,0,0,0,0,4,2\n1,2,200,car,0,0,0,0,0,4,2\n", 2,
                "x"},
        BadCase{"length beyond 1e6 m", "1,1,100,car,0,0,0,0,0,1e7,2\n1,2,200,car,0,0,0,0,0,4,2\n",
                2, "length"},
        BadCase{"time backwards", "1,2,200,car,0,0,0,0,0,4,2\n1,1,100,car,0,0,0,0,0,4,2\n", 3,
                "timestamp_ms"},
        BadCase{"short row", "1,1,100,car,0,0\n1,2,200,car,0,0,0,0,0,4,2\n", 2, ""},
        // Found by tests/fuzz/track_file_fuzz: a frame id far from the others made the frame
        // index allocate terabytes.
        BadCase{"frame id out of range",
                "1,1,100,car,0,0,0,0,0,4,2\n1,480000000000,200,car,0,0,0,0,0,4,2\n", 3, "frame_id"},
        BadCase{"negative frame id", "1,-5,100,car,0,0,0,0,0,4,2\n1,2,200,car,0,0,0,0,0,4,2\n", 2,
                "frame_id"},
        // Unbounded, vx = 1e12 reached the core as a predicted pose, named `poses[1].x`.
        BadCase{"vx beyond 1 km/s", "1,1,100,car,0,0,1e12,0,0,4,2\n1,2,200,car,0,0,0,0,0,4,2\n", 2,
                "vx"},
        BadCase{"vy beyond 1 km/s", "1,1,100,car,0,0,0,0,0,4,2\n1,2,200,car,0,0,0,-1001,0,4,2\n", 3,
                "vy"},
        // A 20 Hz recording: frames 50 ms apart, which every model would run at half speed.
        BadCase{"50 ms frame period", "1,1,100,car,0,0,0,0,0,4,2\n1,2,150,car,0,0,0,0,0,4,2\n", 3,
                "timestamp_ms"},
        BadCase{"timestamp off its frame",
                "1,10,1000,car,0,0,0,0,0,4,2\n1,12,1100,car,0,0,0,0,0,4,2\n", 3, "timestamp_ms"}),
    [](const auto& info) {
      std::string n = info.param.name;
      for (char& ch : n) ch = std::isalnum(static_cast<unsigned char>(ch)) ? ch : '_';
      return n;
    });

// A header error is never skippable: a missing column, and one named twice (which of the two
// holds the values?).
TEST(Loader, HeaderErrorsNameTheColumn) {
  TempDir dir;
  const std::pair<std::string, std::string> headers[] = {
      {"track_id,frame_id,timestamp_ms,agent_type,x,y,vx,vy,length,width", "psi_rad"},
      {"track_id,frame_id,timestamp_ms,agent_type,x,y,vx,vy,psi_rad,length,width,x", "x"}};
  for (const auto& [header, column] : headers) {
    const auto file = dir.write("S/h.csv", header + "\n1,1,100,car,0,0,0,0,0,4,2,5\n");
    try {
      load_recording(file, {.skip_bad_tracks = true});
      ADD_FAILURE() << header << " was read";
    } catch (const TrackFileError& e) {
      EXPECT_EQ(e.line(), 1u);
      EXPECT_EQ(e.field(), column);
    }
  }
}

TEST(Loader, AByteOrderMarkBeforeTheHeaderIsIgnored) {
  TempDir dir;
  const auto file =
      dir.write("S/bom.csv", "\xEF\xBB\xBF" + kHeader + "1,1,100,car,0,0,0,0,0,4,2\n");
  const Recording rec = load_recording(file);
  ASSERT_EQ(rec.tracks.size(), 1u);
  EXPECT_EQ(rec.tracks[0].id, 1);
}

// The site is the parent directory's name: `--data .` made it "." and the session ids
// "./FILE#0", and the maps beside the data were not found.
TEST(Loader, TheSiteDoesNotDependOnHowTheDataDirectoryIsSpelled) {
  TempDir dir;
  dir.write("S/a.csv", kHeader + "1,1,100,car,0,0,0,0,0,4,2\n");
  const auto cwd = std::filesystem::current_path();
  std::filesystem::current_path(dir.path() / "S");
  const auto here = find_track_files(".");
  const auto up = find_track_files("../S/");
  std::filesystem::current_path(cwd);
  for (const auto& files : {here, up}) {
    ASSERT_EQ(files.size(), 1u);
    EXPECT_EQ(load_recording(files[0]).id(), "S/a.csv") << files[0];
  }
}

TEST(Loader, MissingDirectoryAndEmptyDirectory) {
  TempDir dir;
  EXPECT_THROW(find_track_files(dir.path() / "nope"), TrackFileError);
  EXPECT_THROW(find_track_files(dir.path()), TrackFileError);
  EXPECT_THROW(load_recording(dir.path() / "nope.csv.gz"), TrackFileError);
}

TEST(Loader, AGzipFileCutShortIsRejectedNamingTheFile) {
  // A truncated copy: the cut lands where the decompressed text ends at a row boundary or
  // inside a row; either way zlib knows the stream never ended, and so must the loader.
  TempDir dir;
  std::string csv = kHeader;
  for (int f = 1; f <= 4000; ++f) {
    csv += "1," + std::to_string(f) + "," + std::to_string(100 * f) +
           ",car," + std::to_string(f * 0.37) + ",2.5,3.7,0,0,4.5,1.8\n";
  }
  const auto whole = dir.write("S/whole.csv.gz", csv, /*gzip=*/true);
  EXPECT_EQ(load_recording(whole).rows, 4000u);
  const auto size = std::filesystem::file_size(whole);
  for (const auto keep : {size / 2, size - 9, size - 1}) {  // 8-byte trailer: CRC and length
    const auto cut = dir.path() / "S" / ("cut" + std::to_string(keep) + ".csv.gz");
    std::filesystem::copy_file(whole, cut);
    std::filesystem::resize_file(cut, keep);
    try {
      load_recording(cut);
      FAIL() << "a file cut to " << keep << " of " << size << " bytes was read";
    } catch (const TrackFileError& e) {
      EXPECT_EQ(e.file(), cut.string());
      EXPECT_NE(e.reason().find("truncated or corrupt gzip"), std::string::npos) << e.what();
      // zlib's message names the file too; the error names it once.
      EXPECT_EQ(e.reason().find(cut.filename().string()), std::string::npos) << e.what();
    }
  }
}

TEST(Loader, FindsEveryRecordingOfTheDataset) {
  CLEARCERT_SKIP_WITHOUT_RECORDINGS();
  EXPECT_EQ(find_track_files(interaction_dir()).size(), 97u);
}

}  // namespace
}  // namespace clearcert::replay
