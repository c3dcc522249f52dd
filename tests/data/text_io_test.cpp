#include "dynid/data/text_io.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "common/temp_dir.h"
#include "dynid/core/error.h"

namespace dynid::data {
namespace {

using test_support::TempDir;

// Parses `text` as file "f.txt" and returns the error message ("" if none).
std::string ParseError(const std::string& text, const ReadOptions& options = {}) {
  try {
    ParseText(text, "f.txt", options, nullptr);
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

TEST(TextIoTest, WhitespaceWithHeaderAndCrlf) {
  TrajectorySummary s;
  Trajectory t = ParseText("a b\tc\r\n1 2 3\r\n  4\t5   6 \r\n\r\n7 8 9", "dir/f.txt", {}, &s);
  EXPECT_EQ(t.name, "f.txt");
  EXPECT_EQ(t.source, "dir/f.txt");
  ASSERT_EQ(t.columns, (std::vector<std::string>{"a", "b", "c"}));
  ASSERT_EQ(t.rows(), 3);
  EXPECT_EQ(t.values(1, 0), 4.0);
  EXPECT_EQ(t.values(2, 2), 9.0);
  EXPECT_EQ(s.delimiter, Delimiter::kWhitespace);
  EXPECT_TRUE(s.header);
  EXPECT_EQ(s.rows, 3);
  EXPECT_EQ(s.file_columns, 3);
}

// Issue 19: a spreadsheet's UTF-8 byte order mark stayed in the first column's name, so that
// train silently dropped ang_left_s0 and eval said it was missing.
TEST(TextIoTest, ByteOrderMarkIsNotPartOfTheFirstName) {
  Trajectory t = ParseText(
      "\xEF\xBB\xBF"
      "ang_left_s0,b\n1,2\n",
      "f.csv", {}, nullptr);
  EXPECT_EQ(t.columns, (std::vector<std::string>{"ang_left_s0", "b"}));
  EXPECT_EQ(t.values(0, 0), 1.0);
}

// Issue 19: CR-only line endings read as one line ("duplicate column name '0.144'").
TEST(TextIoTest, CarriageReturnOnlyLineEndings) {
  TrajectorySummary s;
  Trajectory t = ParseText("a b\r0.144 2\r\r0.144 4\r", "f.txt", {}, &s);
  ASSERT_EQ(t.columns, (std::vector<std::string>{"a", "b"}));
  ASSERT_EQ(t.rows(), 2);
  EXPECT_EQ(t.values(1, 1), 4.0);
  EXPECT_EQ(ParseError("a b\r1 2\r3\r"), "f.txt:3: expected 2 fields, found 1");
}

// Issue 19: messages echoed raw control bytes (ESC), invalid UTF-8, or stopped at a NUL.
TEST(TextIoTest, MessagesEscapeControlBytesAndInvalidUtf8) {
  EXPECT_EQ(ParseError("a b\n1 \x1b[2J\n"), "f.txt:2:2: non-numeric value '\\x1b[2J' (column 'b')");
  EXPECT_EQ(ParseError(std::string("a b\n1 x\0y\n", 10)),
            "f.txt:2:2: non-numeric value 'x\\x00y' (column 'b')");
  EXPECT_EQ(ParseError("a b\n1 \xff\xfe\n"),
            "f.txt:2:2: non-numeric value '\\xff\\xfe' (column 'b')");
  // Valid UTF-8 is kept as it is.
  EXPECT_EQ(ParseError("\xcf\x84 b\n1 q\xcc\x88\n"),
            "f.txt:2:2: non-numeric value 'q\xcc\x88' (column 'b')");
  EXPECT_EQ(EscapeMessage("\xed\xa0\x80 \xc0\xaf ok\tτ\n"), "\\xed\\xa0\\x80 \\xc0\\xaf ok\tτ\n");
}

TEST(TextIoTest, CommaAutoDetectedNoHeader) {
  TrajectorySummary s;
  Trajectory t = ParseText("1.5, -2e-3 ,+3\n4,5,6\n", "f.csv", {}, &s);
  EXPECT_EQ(s.delimiter, Delimiter::kComma);
  EXPECT_FALSE(s.header);
  ASSERT_EQ(t.columns, (std::vector<std::string>{"col0", "col1", "col2"}));
  EXPECT_EQ(t.values(0, 0), 1.5);
  EXPECT_EQ(t.values(0, 1), -2e-3);
  EXPECT_EQ(t.values(0, 2), 3.0);
  EXPECT_EQ(t.rows(), 2);
}

TEST(TextIoTest, GivenDelimiterAndHeader) {
  ReadOptions o;
  o.delimiter = Delimiter::kWhitespace;
  o.header = HeaderMode::kYes;
  // A numeric header is taken as names when the header is forced.
  Trajectory t = ParseText("10 20\n1 2\n", "f.txt", o, nullptr);
  EXPECT_EQ(t.columns, (std::vector<std::string>{"10", "20"}));
  o.header = HeaderMode::kNo;
  EXPECT_EQ(ParseError("x y\n1 2\n", o), "f.txt:1:1: non-numeric value 'x' (column 'col0')");
}

TEST(TextIoTest, WrongFieldCount) {
  EXPECT_EQ(ParseError("a b c\n1 2 3\n1 2\n"), "f.txt:3: expected 3 fields, found 2");
  EXPECT_EQ(ParseError("a b c\n1 2 3 4\n"), "f.txt:2: expected 3 fields, found 4");
  // The count is checked before the tokens: a short row with a bad token reports the count.
  EXPECT_EQ(ParseError("a,b,c\n1,x\n"), "f.txt:2: expected 3 fields, found 2");
}

TEST(TextIoTest, NonNumericAndNonFinite) {
  EXPECT_EQ(ParseError("a b c\n1 2 3\n1 abc 3\n"),
            "f.txt:3:2: non-numeric value 'abc' (column 'b')");
  EXPECT_EQ(ParseError("a b c\n1 2 3x\n"), "f.txt:2:3: non-numeric value '3x' (column 'c')");
  EXPECT_EQ(ParseError("a b c\n1 nan 3\n"), "f.txt:2:2: non-finite value 'nan' (column 'b')");
  EXPECT_EQ(ParseError("a b c\n1 2 -inf\n"), "f.txt:2:3: non-finite value '-inf' (column 'c')");
  EXPECT_EQ(ParseError("a b c\n1 2 1e999\n"),
            "f.txt:2:3: value '1e999' out of the double range (column 'c')");
  EXPECT_EQ(ParseError("a,b,c\n1,,3\n"), "f.txt:2:2: empty field (column 'b')");
}

TEST(TextIoTest, EmptyFileAndNoRows) {
  EXPECT_EQ(ParseError(""), "f.txt: empty file");
  EXPECT_EQ(ParseError("\n  \r\n"), "f.txt: empty file");
  EXPECT_EQ(ParseError("a b\n"), "f.txt: no data rows");
}

TEST(TextIoTest, BadHeader) {
  EXPECT_EQ(ParseError("a b a\n1 2 3\n"), "f.txt:1:3: duplicate column name 'a' (also column 1)");
  EXPECT_EQ(ParseError("a,,c\n1,2,3\n"), "f.txt:1:2: empty column name");
}

TEST(TextIoTest, SkipPolicyListsDroppedLines) {
  ReadOptions o;
  o.on_bad_row = OnBadRow::kSkip;
  TrajectorySummary s;
  Trajectory t = ParseText("a b\n1 2\nx 3\n4 5\n6\n\n7 8\n9 inf", "f.txt", o, &s);
  ASSERT_EQ(t.rows(), 3);
  EXPECT_EQ(t.values(2, 1), 8.0);
  ASSERT_EQ(s.dropped.size(), 3u);
  EXPECT_EQ(s.dropped[0].line, 3);
  EXPECT_EQ(s.dropped[0].message, "f.txt:3:1: non-numeric value 'x' (column 'a')");
  EXPECT_EQ(s.dropped[1].line, 5);
  EXPECT_EQ(s.dropped[1].message, "f.txt:5: expected 2 fields, found 1");
  EXPECT_EQ(s.dropped[2].line, 8);
  EXPECT_EQ(ParseError("a b\n1\n2\n", o),
            "f.txt: no valid data rows (2 dropped, first: f.txt:2: expected 2 fields, found 1)");
}

TEST(TextIoTest, MissingFile) {
  TempDir dir;
  const std::string p = dir.path() + "/none.csv";
  try {
    ReadTextFile(p, {}, nullptr);
    FAIL();
  } catch (const Error& e) {
    EXPECT_EQ(std::string(e.what()), p + ": cannot open: No such file or directory");
  }
}

TEST(TextIoTest, WriteReadIsLossless) {
  TempDir dir;
  Trajectory t;
  t.name = "x";
  t.columns = {"a", "b"};
  t.values.resize(4, 2);
  t.values << 0.1, 1.0 / 3.0, -1e-310, std::numeric_limits<double>::max(), 123456789.123456789,
      -0.0, std::nextafter(1.0, 2.0), 5e-324;
  for (char d : {',', ' '}) {
    const std::string p = dir.path() + "/t.csv";
    WriteTextFile(p, t, d);
    Trajectory r = ReadTextFile(p, {}, nullptr);
    EXPECT_EQ(r.columns, t.columns);
    ASSERT_EQ(r.rows(), 4);
    for (Eigen::Index i = 0; i < 4; ++i) {
      for (Eigen::Index j = 0; j < 2; ++j) {
        EXPECT_EQ(r.values(i, j), t.values(i, j)) << i << "," << j;
        EXPECT_EQ(std::signbit(r.values(i, j)), std::signbit(t.values(i, j)));
      }
    }
  }
  t.columns[1] = "b,c";
  EXPECT_THROW(WriteTextFile(dir.path() + "/bad.csv", t, ','), Error);
}

}  // namespace
}  // namespace dynid::data
