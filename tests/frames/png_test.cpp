#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <random>

#include <unistd.h>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "evtr/frames/png.hpp"

namespace evtr {
namespace {

namespace fs = std::filesystem;

class Png : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("evtr_png_test_" + std::to_string(::getpid()) + "_" +
                                        ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  fs::path dir_;
};

BinaryFrame random_frame(int w, int h, std::uint32_t seed) {
  std::mt19937 rng(seed);
  std::bernoulli_distribution on(0.3);
  BinaryFrame f{w, h, std::vector<std::uint8_t>(static_cast<std::size_t>(w) * static_cast<std::size_t>(h))};
  for (auto& p : f.data) p = on(rng) ? 1 : 0;
  return f;
}

TEST_F(Png, BinaryFrameRoundTrips) {
  for (auto [w, h] : {std::pair{320, 180}, std::pair{1, 1}, std::pair{41, 3}}) {
    const BinaryFrame f = random_frame(w, h, static_cast<std::uint32_t>(w));
    const fs::path p = dir_ / "frame.png";
    ASSERT_TRUE(write_frame_png(f.view(), p).has_value());
    auto back = read_frame_png(p);
    ASSERT_TRUE(back.has_value()) << back.error().message;
    EXPECT_EQ(back->width, w);
    EXPECT_EQ(back->height, h);
    EXPECT_EQ(back->data, f.data);
  }
}

TEST_F(Png, WrittenAs8BitGrayWithActive255) {
  BinaryFrame f{3, 1, {0, 1, 1}};
  const fs::path p = dir_ / "f.png";
  ASSERT_TRUE(write_frame_png(f.view(), p).has_value());
  const cv::Mat m = cv::imread(p.string(), cv::IMREAD_UNCHANGED);
  ASSERT_EQ(m.type(), CV_8UC1);
  EXPECT_EQ(m.at<std::uint8_t>(0, 0), 0);
  EXPECT_EQ(m.at<std::uint8_t>(0, 1), 255);
  EXPECT_EQ(m.at<std::uint8_t>(0, 2), 255);
}

TEST_F(Png, EncodedInMemoryAsTheFileIsWritten) {
  const BinaryFrame f = random_frame(41, 7, 5);
  auto bytes = encode_frame_png(f.view());
  ASSERT_TRUE(bytes.has_value()) << bytes.error().message;
  const fs::path p = dir_ / "frame.png";
  ASSERT_TRUE(write_frame_png(f.view(), p).has_value());
  std::ifstream in(p, std::ios::binary);
  const std::vector<std::uint8_t> file((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_EQ(*bytes, file);
  const cv::Mat m = cv::imdecode(*bytes, cv::IMREAD_UNCHANGED);
  ASSERT_EQ(m.type(), CV_8UC1);
  for (int y = 0; y < f.height; ++y)
    for (int x = 0; x < f.width; ++x)
      ASSERT_EQ(m.at<std::uint8_t>(y, x), f.view().at(x, y) != 0 ? 255 : 0) << x << "," << y;
  const auto empty = encode_frame_png(FrameView{0, 0, nullptr});
  ASSERT_FALSE(empty.has_value());
  EXPECT_EQ(empty.error().code, ErrorCode::invalid_argument);
}

TEST_F(Png, ExtensionDoesNotChooseTheFormat) {
  const BinaryFrame f = random_frame(16, 8, 2);
  const fs::path p = dir_ / "frame.bin";
  ASSERT_TRUE(write_frame_png(f.view(), p).has_value());
  std::ifstream in(p, std::ios::binary);
  char magic[4] = {};
  in.read(magic, 4);
  EXPECT_EQ(std::string(magic + 1, 3), "PNG");
  auto back = read_frame_png(p);
  ASSERT_TRUE(back.has_value());
  EXPECT_EQ(back->data, f.data);
}

TEST_F(Png, ReadsAnyDepthAndChannelsNonzeroIsActive) {
  // 16-bit gray with small values, and BGRA where only blue is set and alpha is everywhere.
  cv::Mat g16(2, 3, CV_16UC1, cv::Scalar(0));
  g16.at<std::uint16_t>(0, 1) = 1;
  g16.at<std::uint16_t>(1, 2) = 40000;
  ASSERT_TRUE(cv::imwrite((dir_ / "g16.png").string(), g16));
  auto a = read_frame_png(dir_ / "g16.png");
  ASSERT_TRUE(a.has_value());
  EXPECT_EQ(a->data, (std::vector<std::uint8_t>{0, 1, 0, 0, 0, 1}));

  cv::Mat bgra(1, 3, CV_8UC4, cv::Scalar(0, 0, 0, 255));
  bgra.at<cv::Vec4b>(0, 2) = cv::Vec4b(1, 0, 0, 255);
  ASSERT_TRUE(cv::imwrite((dir_ / "bgra.png").string(), bgra));
  auto b = read_frame_png(dir_ / "bgra.png");
  ASSERT_TRUE(b.has_value());
  EXPECT_EQ(b->data, (std::vector<std::uint8_t>{0, 0, 1}));
}

TEST_F(Png, ErrorsNameTheFile) {
  auto missing = read_frame_png(dir_ / "nope.png");
  ASSERT_FALSE(missing.has_value());
  EXPECT_EQ(missing.error().code, ErrorCode::not_found);
  EXPECT_NE(missing.error().message.find("nope.png"), std::string::npos);

  {
    std::ofstream junk(dir_ / "junk.png");
    junk << "this is not a png";
  }
  auto bad = read_frame_png(dir_ / "junk.png");
  ASSERT_FALSE(bad.has_value());
  EXPECT_EQ(bad.error().code, ErrorCode::format);
  EXPECT_NE(bad.error().message.find("junk.png"), std::string::npos);

  const BinaryFrame f = random_frame(4, 4, 1);
  auto unwritable = write_frame_png(f.view(), dir_ / "no_such_dir" / "f.png");
  ASSERT_FALSE(unwritable.has_value());
  EXPECT_EQ(unwritable.error().code, ErrorCode::io);

  EXPECT_FALSE(write_frame_png(FrameView{}, dir_ / "empty.png").has_value());
}

TEST_F(Png, FloatImageIsScaledMinToMax) {
  FloatImage img;
  img.reset(3, 1);
  img.data = {-2.0f, 0.0f, 6.0f};
  ASSERT_TRUE(write_image_png(img, dir_ / "img.png").has_value());
  const cv::Mat m = cv::imread((dir_ / "img.png").string(), cv::IMREAD_UNCHANGED);
  ASSERT_EQ(m.type(), CV_8UC1);
  EXPECT_EQ(m.at<std::uint8_t>(0, 0), 0);
  EXPECT_EQ(m.at<std::uint8_t>(0, 1), 64);
  EXPECT_EQ(m.at<std::uint8_t>(0, 2), 255);

  FloatImage flat;
  flat.reset(2, 2);
  for (auto& v : flat.data) v = 3.0f;
  ASSERT_TRUE(write_image_png(flat, dir_ / "flat.png").has_value());
  EXPECT_FALSE(write_image_png(FloatImage{}, dir_ / "none.png").has_value());
}

}  // namespace
}  // namespace evtr
