// Deterministic mutation ("fuzz") test of the readers: the shipped small files (and a synthetic
// dump and run-directory table) are damaged in many reproducible ways — byte flips, deletions,
// truncations, inserted huge numbers, NaN, byte-order marks, odd line ends, long tokens and long
// lines — and every case must either parse into a valid packing or throw InputError with a
// message of bounded length. Any other exception, or a crash, is a failure.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <random>
#include <sstream>
#include <typeinfo>
#include <unordered_set>

#include "io/csv.hpp"
#include "io/reader.hpp"
#include "io_test_util.hpp"

namespace packrelax {
namespace {

constexpr int kCasesPerSeed = 1000;
constexpr std::uint64_t kRandomSeed = 20240611;
constexpr std::size_t kMaxMessage = 2000;  // an error names a few lines and tokens, never a file

std::string head_of(const std::filesystem::path& p, int lines) {
  std::ifstream in(p, std::ios::binary);
  std::string out, l;
  for (int k = 0; k < lines && std::getline(in, l); ++k) out += l + "\n";
  return out;
}

std::string synthetic_dump() {
  std::ostringstream s;
  for (int frame = 0; frame < 2; ++frame) {
    s << "ITEM: TIMESTEP\n" << 100 * frame << "\nITEM: NUMBER OF ATOMS\n30\nITEM: BOX BOUNDS pp pp ff\n"
      << "0 4\n0 4\n0 6\nITEM: ATOMS id type x y z radius vx\n";
    for (int k = 0; k < 30; ++k)
      s << k + 1 << " 1 " << k % 3 + 0.01 * frame << " " << (k / 3) % 5 << " " << k / 15 << " 0.5 0\n";
  }
  return s.str();
}

std::string synthetic_table() {
  std::ostringstream s;
  s << "i,id,x,fixed\n";
  for (int k = 0; k < 20; ++k) s << k << "," << k + 7 << "," << 0.25 * k << "," << k % 2 << "\n";
  return s.str();
}

// One reproducible damage to `text`, and what it was (for the failure message).
std::string mutate(std::string text, std::mt19937_64& rng, std::string& what) {
  static const std::vector<std::string> tokens = {
      "1e999", "-1e308", "1e308", "1e300", "1e-320", "nan", "NaN", "inf", "-inf", "-0", "0x1p3", "1e", "--1",
      "9223372036854775808", "-9223372036854775809", "\xEF\xBB\xBF", "\xFF\xFE", "\r", "\n", "\r\n", ",", ",,",
      "#", " ", "\t", "\x01", std::string(1, '\0'), "ITEM: ATOMS id x y z", "ITEM: TIMESTEP", "ITEM: NUMBER OF ATOMS",
      "x,y,z", "id x y z r", "# columns: x y z d", std::string(5000, '9'), "1." + std::string(3000, '0') + "1"};
  auto pos = [&] { return text.empty() ? std::size_t{0} : std::uniform_int_distribution<std::size_t>(0, text.size())(rng); };
  const int kind = std::uniform_int_distribution<int>(0, 7)(rng);
  switch (kind) {
    case 0: {  // flip one bit of one byte
      if (text.empty()) break;
      const std::size_t p = pos() % text.size();
      text[p] = static_cast<char>(text[p] ^ (1 << std::uniform_int_distribution<int>(0, 7)(rng)));
      what += "bitflip@" + std::to_string(p) + " ";
      break;
    }
    case 1: {  // a random byte
      if (text.empty()) break;
      const std::size_t p = pos() % text.size();
      text[p] = static_cast<char>(std::uniform_int_distribution<int>(0, 255)(rng));
      what += "byte@" + std::to_string(p) + " ";
      break;
    }
    case 2: {  // truncate
      const std::size_t p = pos();
      text.resize(p);
      what += "truncate@" + std::to_string(p) + " ";
      break;
    }
    case 3: {  // delete a range
      const std::size_t p = pos();
      const std::size_t n = std::uniform_int_distribution<std::size_t>(1, 200)(rng);
      text.erase(p, n);
      what += "erase@" + std::to_string(p) + "+" + std::to_string(n) + " ";
      break;
    }
    case 4:
    case 5: {  // insert a token
      const std::size_t p = pos();
      const auto& t = tokens[std::uniform_int_distribution<std::size_t>(0, tokens.size() - 1)(rng)];
      text.insert(p, t);
      what += "insert@" + std::to_string(p) + ":" + t.substr(0, 12) + " ";
      break;
    }
    case 6: {  // replace the number at a random place with a huge or non-finite one
      const std::size_t p = text.find_first_of("0123456789", pos());
      if (p == std::string::npos) break;
      const std::size_t e = text.find_first_not_of("0123456789.-+eE", p);
      const auto& t = tokens[std::uniform_int_distribution<std::size_t>(0, 4)(rng)];
      text.replace(p, (e == std::string::npos ? text.size() : e) - p, t);
      what += "number@" + std::to_string(p) + ":" + t + " ";
      break;
    }
    case 7: {  // a long line of fields
      const std::size_t p = text.find('\n', pos());
      const int n = std::uniform_int_distribution<int>(1, 3000)(rng);
      std::string line;
      for (int k = 0; k < n; ++k) line += "0 ";
      text.insert(p == std::string::npos ? text.size() : p + 1, line + "\n");
      what += "fields:" + std::to_string(n) + " ";
      break;
    }
  }
  return text;
}

void expect_valid(const Packing& p, const std::string& what) {
  ASSERT_GE(p.size(), 1u) << what;
  ASSERT_EQ(p.ids.size(), p.size()) << what;
  ASSERT_TRUE(p.radii.empty() || p.radii.size() == p.size()) << what;
  std::unordered_set<std::int64_t> ids(p.ids.begin(), p.ids.end());
  ASSERT_EQ(ids.size(), p.size()) << what;
  for (std::size_t k = 0; k < p.size(); ++k) {
    ASSERT_TRUE(p.centres[k].allFinite()) << what;
    if (p.has_radii()) {
      ASSERT_TRUE(std::isfinite(p.radii[k]) && p.radii[k] > 0) << what;
    }
  }
}

// Runs `read` on the damaged file; InputError is an accepted answer, anything else a failure.
template <class Read>
void expect_parse_or_input_error(Read&& read, const std::string& what, int& parsed, int& rejected) {
  try {
    read();
    ++parsed;
  } catch (const InputError& e) {
    ++rejected;
    EXPECT_LT(std::string(e.what()).size(), kMaxMessage) << what << ": " << std::string(e.what()).substr(0, 300);
  } catch (const std::exception& e) {
    ADD_FAILURE() << what << ": " << typeid(e).name() << ": " << e.what();
  }
}

struct Seed {
  std::string name;
  std::string text;
};

std::vector<Seed> seeds() {
  const auto data = testing::source_dir() / "data";
  return {{"fcc_small.txt", head_of(data / "fcc_small.txt", 60)},
          {"voropp_cylinder_tomo.csv", head_of(data / "voropp_cylinder_tomo.csv", 60)},
          {"pg_10000_periodic.txt", head_of(data / "pg_10000_periodic.txt", 60)},
          {"voropp_pack_cylinder.txt", head_of(data / "voropp_pack_cylinder.txt", 60)},
          {"synthetic.dump", synthetic_dump()}};
}

TEST(ReaderMutation, EveryDamagedPackingParsesOrIsAnInputError) {
  const auto dir = testing::scratch_dir("reader_mutation");
  std::mt19937_64 rng(kRandomSeed);
  int parsed = 0, rejected = 0;
  for (const auto& seed : seeds()) {
    ASSERT_GT(seed.text.size(), 100u) << seed.name;
    for (int c = 0; c < kCasesPerSeed; ++c) {
      std::string what = seed.name + " case " + std::to_string(c) + ": ";
      std::string text = seed.text;
      const int rounds = std::uniform_int_distribution<int>(1, 3)(rng);
      for (int r = 0; r < rounds; ++r) text = mutate(std::move(text), rng, what);
      // A new file per case: rewriting one file makes ext4 flush it to disk at every close.
      const auto f = io_test::write_text(
          dir, "case" + std::to_string(c) + std::filesystem::path(seed.name).extension().string(), text);
      expect_parse_or_input_error([&] { expect_valid(read_packing(f), what); }, what, parsed, rejected);
      if (c % 4 == 0) {  // the explicit-layout path as well
        ReadOptions o;
        o.format = FileFormat::Text;
        o.columns = "id,x,y,z,-";
        expect_parse_or_input_error([&] { expect_valid(read_packing(f, o), what); }, what, parsed, rejected);
      }
      std::filesystem::remove(f);
    }
  }
  // Both outcomes occur: the mutations are neither all harmless nor all fatal.
  EXPECT_GT(parsed, 100);
  EXPECT_GT(rejected, 100);
}

TEST(ReaderMutation, EveryDamagedTableReadsOrIsAnInputError) {
  const auto dir = testing::scratch_dir("table_mutation");
  std::mt19937_64 rng(kRandomSeed + 1);
  int parsed = 0, rejected = 0;
  const std::string seed = synthetic_table();
  for (int c = 0; c < kCasesPerSeed; ++c) {
    std::string what = "table case " + std::to_string(c) + ": ";
    const auto f = io_test::write_text(dir, "table" + std::to_string(c) + ".csv", mutate(seed, rng, what));
    expect_parse_or_input_error(
        [&] {
          CsvReader csv(f);
          const auto x = csv.require("x");
          const auto id = csv.require("id");
          const auto fixed = csv.require("fixed");
          while (csv.next()) {
            EXPECT_TRUE(std::isfinite(csv.number(x))) << what;
            (void)csv.integer(id);
            (void)csv.flag(fixed);
          }
        },
        what, parsed, rejected);
    std::filesystem::remove(f);
  }
  EXPECT_GT(parsed, 20);
  EXPECT_GT(rejected, 20);
}

}  // namespace
}  // namespace packrelax
