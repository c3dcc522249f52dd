#include "dynid/train/train_config.h"
#include "common/error_message.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <fmt/format.h>

#include <functional>
#include <optional>
#include <utility>

#include "dynid/core/error.h"

namespace dynid::train {
namespace {

using test_support::ErrorMessage;

TrainConfig Parse(const std::string& text, const std::vector<std::string>& overrides = {}) {
  io::Config c = io::Config::FromString(text, "t.toml", "/cfg", overrides);
  return TrainConfig::FromConfig(c);
}

TEST(TrainConfigTest, ShippedNidExperimentHasTheStudySetUp) {
  io::Config c = io::Config::FromFile(
      std::string(DYNID_SOURCE_DIR) + "/experiments/baxter/nid.toml", {"data.dir=/data"});
  TrainConfig t = TrainConfig::FromConfig(c);
  EXPECT_EQ(t.model.kind, ModelKind::kBrnn);
  EXPECT_EQ(t.model.units, (std::vector<std::int64_t>{64}));
  EXPECT_EQ(t.data.past, 5);
  EXPECT_EQ(t.data.future, 5);
  EXPECT_EQ(t.data.dir, std::filesystem::path("/data"));
  EXPECT_EQ(t.optimizer.kind, OptimizerKind::kAdam);
  EXPECT_DOUBLE_EQ(t.optimizer.lr, 1e-3);
  EXPECT_EQ(t.training.batch, 32);
  EXPECT_EQ(t.training.epochs, 200);
  // Validation on a whole recording by default (issue 17 item 4); the study's shuffle split
  // is an override.
  EXPECT_EQ(t.split.kind, SplitKind::kTrajectory);
  EXPECT_EQ(t.split.validation_trajectories, 1);
  EXPECT_EQ(t.normalization.inputs, data::NormalizerKind::kZScore);
}

// A dropout that would change nothing is refused: it acts between dense hidden layers only
// (a BRNN LOTO with dropout 0.2 came out bit for bit as the one without, 2026-12-24).
TEST(TrainConfigTest, DropoutWithoutDenseHiddenLayersIsRefused) {
  EXPECT_EQ(ErrorMessage([] { Parse("[model]\ndropout = 0.2\n[data]\ndir = \"d\"\n"); }),
            "t.toml:2:11: model.dropout acts between dense hidden layers (mlp, relu, or lstm "
            "with model.hidden); a brnn model has none, so it would change nothing");
  EXPECT_NO_THROW(Parse("[model]\nkind = \"mlp\"\ndropout = 0.2\n[data]\ndir = \"d\"\n"));
  EXPECT_NO_THROW(Parse(
      "[model]\nkind = \"lstm\"\nunits = [8]\nhidden = [4]\ndropout = 0.2\n[data]\ndir = \"d\"\n"));
}

// training.input_noise: a σ ≥ 0, for networks trained by steps (a closed-form fit has none).
TEST(TrainConfigTest, InputNoiseIsANonNegativeSigmaForSteppedNetworks) {
  EXPECT_EQ(Parse("[data]\ndir = \"d\"\n[training]\ninput_noise = 0.05\n").training.input_noise,
            0.05);
  EXPECT_EQ(Parse("[data]\ndir = \"d\"\n").training.input_noise, 0.0);
  EXPECT_THAT(ErrorMessage([] { Parse("[data]\ndir = \"d\"\n[training]\ninput_noise = -0.1\n"); }),
              ::testing::HasSubstr("training.input_noise must be a finite number >= 0"));
  EXPECT_THAT(
      ErrorMessage([] {
        Parse("[model]\nkind = \"ols\"\n[data]\ndir = \"d\"\n[training]\ninput_noise = 0.1\n");
      }),
      ::testing::HasSubstr(
          "training.input_noise applies to networks trained by steps; a ols model"));
}

TEST(TrainConfigTest, KindDependentDefaults) {
  TrainConfig mlp = Parse("[model]\nkind = \"mlp\"\n[data]\ndir = \"d\"\n");
  EXPECT_EQ(mlp.model.hidden, (std::vector<std::int64_t>{64, 128, 64}));
  TrainConfig relu = Parse("[model]\nkind = \"relu\"\n[data]\ndir = \"d\"\n");
  EXPECT_EQ(relu.model.hidden, (std::vector<std::int64_t>{100}));
  EXPECT_EQ(relu.model.activation, nn::Activation::kLeakyRelu);
  EXPECT_EQ(relu.data.dir, std::filesystem::path("/cfg/d"));
}

TEST(TrainConfigTest, BadConfigsNameTheKey) {
  EXPECT_EQ(
      ErrorMessage([] { Parse("[model]\nkind = \"cnn\"\n"); }),
      "t.toml:2:8: key 'model.kind' is 'cnn', expected one of: brnn, gru, brnn_lstm, lstm, mlp, "
      "relu, ols, poly");
  EXPECT_EQ(
      ErrorMessage([] { Parse("[data]\ndir = \"d\"\n[training]\nepoch = 3\n"); }),
      "t.toml:4:9: unknown key 'training.epoch' (known in [training]: batch, checkpoint_every, "
      "epochs, input_noise, patience, restore_best, seed, threads)");
  EXPECT_EQ(ErrorMessage([] { Parse("[model]\nunits = [0]\n[data]\ndir = \"d\"\n"); }),
            "t.toml:2:9: model.units must list layer sizes in [1, 16384]");
  EXPECT_EQ(ErrorMessage([] { Parse(""); }),
            "t.toml: data.dir is not set (use --set data.dir=PATH)");
  // A bad value from --set names the argument, not the file.
  EXPECT_EQ(ErrorMessage([] { Parse("[data]\ndir = \"d\"\n", {"split.train_fraction=1.5"}); }),
            "--set 'split.train_fraction=1.5': split.train_fraction must be in (0, 1)");
  EXPECT_EQ(ErrorMessage([] { Parse("[data]\ndir = \"d\"\n", {"training.epochs=\"x\""}); }),
            "--set 'training.epochs=\"x\"': key 'training.epochs' must be an integer, found a "
            "string");
}

// data.sequence = "series" is the lstm's sequence-to-sequence training: other kinds and
// windows are refused by key.
TEST(TrainConfigTest, SeriesSequenceIsForWholeSeriesLstmOnly) {
  const std::string base =
      "[model]\nkind = \"lstm\"\nunits = [4]\n[data]\ndir = \"d\"\npast = 0\nfuture = 0\n"
      "sequence = \"series\"\n[split]\nkind = \"trajectory\"\n";
  const TrainConfig ok = Parse(base);
  EXPECT_EQ(ok.data.sequence, SequenceMode::kSeries);
  EXPECT_EQ(Parse("[data]\ndir = \"d\"\n").data.sequence, SequenceMode::kWindow);
  EXPECT_EQ(ErrorMessage([&] { Parse(base, {"model.kind=\"gru\""}); }),
            "t.toml:8:12: data.sequence = \"series\" trains model.kind = \"lstm\" only (sequence "
            "to sequence); a gru model is many-to-one: use data.sequence = \"window\"");
  EXPECT_EQ(ErrorMessage([&] { Parse(base, {"data.past=10"}); }),
            "--set 'data.past=10': data.past must be 0: with data.sequence = \"series\" the LSTM "
            "reads each whole series from its first sample, so there is no window around a sample");
  EXPECT_THAT(ErrorMessage([&] { Parse(base, {"data.future=2"}); }),
              testing::HasSubstr("data.future must be 0"));
  EXPECT_THAT(ErrorMessage([&] { Parse(base, {"split.kind=\"shuffle\""}); }),
              testing::HasSubstr("split.kind = \"shuffle\" splits single samples"));
  EXPECT_THAT(ErrorMessage([&] { Parse(base, {"data.sequence=\"seq\""}); }),
              testing::HasSubstr("expected one of: window, series"));
}

// Issue 19: integers wrapped at 32 bits (units = [4294967300] trained a 4-unit model, epochs =
// 2147483648 ran 0 epochs, past = 4294967298 acted as 2) and lr = inf was refused deep in the
// optimiser without naming the key. Each key has limits; messages give file:line:column or the
// --set argument.
TEST(TrainConfigTest, NumbersOutsideTheirKeysLimitsNameKeyAndPlace) {
  EXPECT_EQ(ErrorMessage([] { Parse("[model]\nunits = [4294967300]\n[data]\ndir = \"d\"\n"); }),
            "t.toml:2:9: model.units must list layer sizes in [1, 16384]");
  EXPECT_EQ(ErrorMessage([] { Parse("[data]\ndir = \"d\"\n[training]\nepochs = 2147483648\n"); }),
            "t.toml:4:10: training.epochs must be in [1, 1000000000], got 2147483648");
  EXPECT_EQ(ErrorMessage([] { Parse("[data]\ndir = \"d\"\npast = 4294967298\n"); }),
            "t.toml:3:8: data.past must be in [0, 1000000], got 4294967298");
  EXPECT_EQ(ErrorMessage([] { Parse("[data]\ndir = \"d\"\n[optimizer]\nlr = inf\n"); }),
            "t.toml:4:6: key 'optimizer.lr' must be a finite number, found inf");
  EXPECT_EQ(ErrorMessage([] { Parse("[data]\ndir = \"d\"\n", {"optimizer.lr=nan"}); }),
            "--set 'optimizer.lr=nan': key 'optimizer.lr' must be a finite number, found nan");
  EXPECT_EQ(ErrorMessage([] { Parse("[data]\ndir = \"d\"\n", {"data.future=-3"}); }),
            "--set 'data.future=-3': data.future must be in [0, 1000000], got -3");
  // A message about a whole table blames the --set that changed a key of it.
  EXPECT_EQ(
      ErrorMessage(
          [] { Parse("[data]\ndir = \"d\"\n[optimizer]\nkind = \"lm\"\n", {"optimizer.mu=-1"}); }),
      "--set 'optimizer.mu=-1': optimizer: need mu > 0, 0 < mu_dec < 1 < mu_inc, mu_max > mu");
}

// Every choice key: a value outside its list names the key, the place (file:line:col or the
// --set argument) and the allowed values, as io::Config::GetChoice words it.
TEST(TrainConfigTest, BadChoiceNamesKeyPlaceAndAllowedValues) {
  struct Case {
    const char* table;
    const char* key;
    const char* allowed;
  };
  const Case cases[] = {
      {"model", "kind", "brnn, gru, brnn_lstm, lstm, mlp, relu, ols, poly"},
      {"model", "configuration", "nid, sid, esid"},
      {"model", "stability", "iss, diss"},
      {"data", "sequence", "window, series"},
      {"data", "on_bad_row", "error, skip"},
      {"split", "kind", "shuffle, trajectory, chronological"},
      {"normalization", "inputs", "none, zscore, minmax01, minmax11"},
      {"normalization", "outputs", "none, zscore, minmax01, minmax11"},
      {"optimizer", "kind", "adam, lm"},
      {"optimizer", "l2_mode", "loss, decoupled"},
  };
  for (const Case& c : cases) {
    // The key on line 4 in its own table ([data] continued by a blank line).
    const bool data_table = std::string(c.table) == "data";
    const std::string text = "[data]\ndir = \"d\"\n" +
                             (data_table ? std::string("\n") : fmt::format("[{}]\n", c.table)) +
                             c.key + " = \"bogus\"\n";
    const std::string key = std::string(c.table) + "." + c.key;
    const int column = static_cast<int>(std::string(c.key).size()) + 4;
    EXPECT_EQ(ErrorMessage([&] { Parse(text); }),
              fmt::format("t.toml:4:{}: key '{}' is 'bogus', expected one of: {}", column, key,
                          c.allowed))
        << key;
    EXPECT_EQ(ErrorMessage([&] { Parse("[data]\ndir = \"d\"\n", {key + "=\"bogus\""}); }),
              fmt::format("--set '{}=\"bogus\"': key '{}' is 'bogus', expected one of: {}", key,
                          key, c.allowed))
        << key;
  }
}

// Each spelling read back gives its value, and each value written gives its spelling.
template <typename E, typename ToString, typename FromString>
void ExpectRoundTrip(const std::vector<std::pair<E, std::string>>& spellings, ToString to_string,
                     FromString from_string) {
  for (const auto& [value, name] : spellings) {
    EXPECT_EQ(std::string(to_string(value)), name);
    EXPECT_EQ(from_string(to_string(value)), value) << name;
  }
}

TEST(TrainConfigTest, EnumsRoundTripThroughTheirSpellings) {
  ExpectRoundTrip<ModelKind>({{ModelKind::kBrnn, "brnn"},
                              {ModelKind::kGru, "gru"},
                              {ModelKind::kBrnnLstm, "brnn_lstm"},
                              {ModelKind::kLstm, "lstm"},
                              {ModelKind::kMlp, "mlp"},
                              {ModelKind::kRelu, "relu"},
                              {ModelKind::kOls, "ols"},
                              {ModelKind::kPoly, "poly"}},
                             ModelKindToString, StringToModelKind);
  ExpectRoundTrip<ModelConfiguration>({{ModelConfiguration::kNid, "nid"},
                                       {ModelConfiguration::kSid, "sid"},
                                       {ModelConfiguration::kEsid, "esid"}},
                                      ModelConfigurationToString, StringToModelConfiguration);
  ExpectRoundTrip<SequenceMode>(
      {{SequenceMode::kWindow, "window"}, {SequenceMode::kSeries, "series"}}, SequenceModeToString,
      StringToSequenceMode);
  EXPECT_EQ(NormalizationToString(std::nullopt), "none");
  EXPECT_EQ(NormalizationToString(data::NormalizerKind::kMinMaxSymmetric), "minmax11");
  ExpectRoundTrip<data::OnBadRow>(
      {{data::OnBadRow::kError, "error"}, {data::OnBadRow::kSkip, "skip"}}, data::OnBadRowToString,
      data::StringToOnBadRow);
  // The config's values parse to the enums (the boundary): one key per table.
  const TrainConfig t = Parse(
      "[model]\nkind = \"gru\"\nconfiguration = \"esid\"\nstability = \"diss\"\n[data]\n"
      "dir = \"d\"\non_bad_row = \"skip\"\n[split]\nkind = \"chronological\"\n"
      "[normalization]\ninputs = \"none\"\noutputs = \"minmax11\"\n[optimizer]\n"
      "l2_mode = \"decoupled\"\n");
  EXPECT_EQ(t.model.kind, ModelKind::kGru);
  EXPECT_EQ(t.model.configuration, ModelConfiguration::kEsid);
  EXPECT_EQ(t.model.stability, StabilityResidual::kDiss);
  EXPECT_EQ(t.data.on_bad_row, data::OnBadRow::kSkip);
  EXPECT_EQ(t.split.kind, SplitKind::kChronological);
  EXPECT_EQ(t.normalization.inputs, std::nullopt);
  EXPECT_EQ(t.normalization.outputs, data::NormalizerKind::kMinMaxSymmetric);
  EXPECT_EQ(t.optimizer.l2_mode, optim::WeightDecayType::kDecoupled);
  // The other values of the remaining keys; "loss" as experiments/lstm-hydraulic/table2.toml
  // spells it.
  const TrainConfig u = Parse(
      "[model]\nkind = \"lstm\"\nactivation = \"leaky_relu\"\n[data]\ndir = \"d\"\n"
      "sequence = \"series\"\npast = 0\nfuture = 0\n[split]\nkind = \"trajectory\"\n"
      "[optimizer]\nkind = \"lm\"\nl2_mode = \"loss\"\n");
  EXPECT_EQ(u.model.activation, nn::Activation::kLeakyRelu);
  EXPECT_EQ(u.data.sequence, SequenceMode::kSeries);
  EXPECT_EQ(u.split.kind, SplitKind::kTrajectory);
  EXPECT_EQ(u.optimizer.kind, OptimizerKind::kLm);
  EXPECT_EQ(u.optimizer.l2_mode, optim::WeightDecayType::kL2);
}

// model.kind lists the kinds nn lists (train's value list beside nn's table): a kind added to
// nn but not here would fail this.
TEST(TrainConfigTest, ModelKindListsNnsKinds) {
  const std::string nn_error = ErrorMessage([] { StringToModelKind("bogus"); });
  const std::string config_error =
      ErrorMessage([] { Parse("[data]\ndir = \"d\"\n[model]\nkind = \"bogus\"\n"); });
  const std::string list = "expected one of: ";
  ASSERT_NE(nn_error.find(list), std::string::npos) << nn_error;
  ASSERT_NE(config_error.find(list), std::string::npos) << config_error;
  EXPECT_EQ(config_error.substr(config_error.find(list)), nn_error.substr(nn_error.find(list)));
}

// optimizer.l2_mode takes optim's spellings, whose table lists "loss" for kL2; optim's alias
// "l2" is not a configuration spelling (the files accept what they accepted).
TEST(TrainConfigTest, L2ModeIsSpeltByOptim) {
  EXPECT_EQ(std::string(optim::WeightDecayTypeToString(TrainConfig{}.optimizer.l2_mode)), "loss");
  EXPECT_EQ(ErrorMessage([] { Parse("[data]\ndir = \"d\"\n[optimizer]\nl2_mode = \"l2\"\n"); }),
            "t.toml:4:11: key 'optimizer.l2_mode' is 'l2', expected one of: loss, decoupled");
}

TEST(TrainConfigTest, UnknownSpellingsListTheAllowedValues) {
  EXPECT_EQ(ErrorMessage([] { StringToModelKind("cnn"); }),
            "unknown model kind 'cnn', expected one of: brnn, gru, brnn_lstm, lstm, mlp, relu, "
            "ols, poly");
  EXPECT_EQ(ErrorMessage([] { StringToModelConfiguration("xid"); }),
            "unknown model configuration 'xid', expected one of: nid, sid, esid");
}

}  // namespace
}  // namespace dynid::train
