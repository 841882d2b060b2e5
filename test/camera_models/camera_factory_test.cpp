// The factory: camodocal / VINS-Mono YAML layout, round trips through writeYaml, and errors.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <string>

#include "camera_test_fixtures.h"
#include "vins/common/config_reader.h"

namespace vins::camera_models {
namespace {

/// A file path unique to the running test and process, removed at the end of the test.
class TempYaml {
 public:
  explicit TempYaml(const std::string& tag) {
    const ::testing::TestInfo* info = ::testing::UnitTest::GetInstance()->current_test_info();
    path_ = (std::filesystem::temp_directory_path() /
             ("vins_camera_" + std::string(info->test_suite_name()) + "_" + info->name() + "_" +
              tag + "_" + std::to_string(::getpid()) + ".yaml"))
                .string();
  }
  TempYaml(const TempYaml&) = delete;
  TempYaml& operator=(const TempYaml&) = delete;
  ~TempYaml() {
    std::error_code ec;
    std::filesystem::remove(path_, ec);
  }
  const std::string& path() const { return path_; }
  void write(const std::string& text) const { std::ofstream(path_) << text; }

 private:
  std::string path_;
};

/// The camera part of VINS-Mono's euroc_config.yaml, with some of the estimator keys around it.
std::string eurocConfigText() {
  return "%YAML:1.0\n"
         "imu_topic: \"/imu0\"\n"
         "image_topic: \"/cam0/image_raw\"\n"
         "output_path: \"/tmp/\"\n"
         "\n"
         "#camera calibration \n"
         "model_type: PINHOLE\n"
         "camera_name: camera\n"
         "image_width: 752\n"
         "image_height: 480\n"
         "distortion_parameters:\n"
         "   k1: -2.917e-01\n"
         "   k2: 8.228e-02\n"
         "   p1: 5.333e-05\n"
         "   p2: -1.578e-04\n"
         "projection_parameters:\n"
         "   fx: 4.616e+02\n"
         "   fy: 4.603e+02\n"
         "   cx: 3.630e+02\n"
         "   cy: 2.481e+02\n"
         "\n"
         "estimate_extrinsic: 1\n";
}

std::string replace(std::string text, const std::string& from, const std::string& to) {
  const std::size_t at = text.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  if (at != std::string::npos) text.replace(at, from.size(), to);
  return text;
}

/// The message of the ConfigError that cameraFromYaml(@p path) throws ("" when it does not).
std::string factoryError(const std::string& path) {
  try {
    cameraFromYaml(path);
  } catch (const ConfigError& e) {
    return e.what();
  }
  ADD_FAILURE() << "cameraFromYaml(" << path << ") did not throw a ConfigError";
  return "";
}

void expectRoundTrip(const Camera& camera) {
  TempYaml file(modelTypeName(camera.modelType()));
  camera.writeYaml(file.path());
  const CameraPtr back = cameraFromYaml(file.path());
  ASSERT_NE(back, nullptr);
  EXPECT_EQ(back->modelType(), camera.modelType());
  EXPECT_EQ(back->cameraName(), camera.cameraName());
  EXPECT_EQ(back->imageWidth(), camera.imageWidth());
  EXPECT_EQ(back->imageHeight(), camera.imageHeight());
  EXPECT_EQ(back->parameters(), camera.parameters());  // bit-identical
  EXPECT_EQ(back->toString(), camera.toString());
}

TEST(CameraFactory, ModelTypeNames) {
  EXPECT_EQ(modelTypeName(ModelType::kPinhole), "PINHOLE");
  EXPECT_EQ(modelTypeName(ModelType::kKannalaBrandt), "KANNALA_BRANDT");
  EXPECT_EQ(modelTypeName(ModelType::kMei), "MEI");
  EXPECT_EQ(modelTypeFromName("KANNALA_BRANDT"), ModelType::kKannalaBrandt);
  EXPECT_EQ(modelTypeFromName("mei"), ModelType::kMei);
  EXPECT_EQ(modelTypeFromName("SCARAMUZZA"), std::nullopt);
}

TEST(CameraFactory, YamlRoundTripPinhole) {
  expectRoundTrip(PinholeCamera(vins_test::eurocCam0Params()));
}

TEST(CameraFactory, YamlRoundTripKannalaBrandt) {
  expectRoundTrip(KannalaBrandtCamera(vins_test::fisheyeParams()));
}

TEST(CameraFactory, YamlRoundTripMei) { expectRoundTrip(MeiCamera(vins_test::meiParams())); }

TEST(CameraFactory, YamlRoundTripKeepsAwkwardValues) {
  MeiParams p = vins_test::meiParams();
  p.xi = 0.0;  // written as an integer-looking "0."
  p.k1 = 1.0 / 3.0;
  p.k2 = -1e-300;
  p.u0 = 376.0;
  expectRoundTrip(MeiCamera(p));
}

TEST(CameraFactory, ReadsVinsMonoEurocConfig) {
  TempYaml file("euroc");
  file.write(eurocConfigText());
  const CameraPtr camera = cameraFromYaml(file.path());
  ASSERT_EQ(camera->modelType(), ModelType::kPinhole);
  EXPECT_EQ(camera->cameraName(), "camera");
  EXPECT_EQ(camera->imageWidth(), 752);
  EXPECT_EQ(camera->imageHeight(), 480);
  EXPECT_EQ(camera->parameters(), (std::vector<double>{-2.917e-01, 8.228e-02, 5.333e-05,
                                                       -1.578e-04, 4.616e+02, 4.603e+02,
                                                       3.630e+02, 2.481e+02}));
  const auto* pinhole = dynamic_cast<const PinholeCamera*>(camera.get());
  ASSERT_NE(pinhole, nullptr);
  EXPECT_EQ(pinhole->params().fx, 461.6);
}

TEST(CameraFactory, ReadsKannalaBrandtAndMeiLayouts) {
  TempYaml kb("kb");
  kb.write(
      "%YAML:1.0\nmodel_type: KANNALA_BRANDT\ncamera_name: camera\nimage_width: 752\n"
      "image_height: 480\nprojection_parameters:\n   k2: -0.01\n   k3: 0.02\n   k4: -0.005\n"
      "   k5: 0.001\n   mu: 190\n   mv: 189.5\n   u0: 376\n   v0: 240\n");
  const CameraPtr fisheye = cameraFromYaml(kb.path());
  EXPECT_EQ(fisheye->modelType(), ModelType::kKannalaBrandt);
  EXPECT_EQ(fisheye->parameters(),
            (std::vector<double>{-0.01, 0.02, -0.005, 0.001, 190, 189.5, 376, 240}));

  TempYaml mei("mei");
  mei.write(
      "%YAML:1.0\nmodel_type: MEI\ncamera_name: camera\nimage_width: 752\nimage_height: 480\n"
      "mirror_parameters:\n   xi: 1.4\ndistortion_parameters:\n   k1: -0.08\n   k2: 0.02\n"
      "   p1: 5e-4\n   p2: -3e-4\nprojection_parameters:\n   gamma1: 560\n   gamma2: 555\n"
      "   u0: 375.2\n   v0: 241.7\n");
  const CameraPtr omni = cameraFromYaml(mei.path());
  EXPECT_EQ(omni->modelType(), ModelType::kMei);
  EXPECT_EQ(omni->parameters(), MeiCamera(vins_test::meiParams()).parameters());
}

TEST(CameraFactory, UnknownModelTypeNamesKeyValueAndAcceptedModels) {
  TempYaml file("bad_model");
  file.write(replace(eurocConfigText(), "model_type: PINHOLE", "model_type: PINHOLE_FISHEYE"));
  const std::string message = factoryError(file.path());
  EXPECT_NE(message.find("model_type"), std::string::npos) << message;
  EXPECT_NE(message.find("PINHOLE_FISHEYE"), std::string::npos) << message;
  EXPECT_NE(message.find("KANNALA_BRANDT"), std::string::npos) << message;
  EXPECT_NE(message.find("MEI"), std::string::npos) << message;
  EXPECT_NE(message.find(file.path()), std::string::npos) << message;
}

TEST(CameraFactory, ModelTypeIsCaseInsensitiveLikeCamodocal) {
  TempYaml file("lower");
  file.write(replace(eurocConfigText(), "model_type: PINHOLE", "model_type: pinhole"));
  EXPECT_EQ(cameraFromYaml(file.path())->modelType(), ModelType::kPinhole);
}

TEST(CameraFactory, MissingKeysAreNamed) {
  for (const std::string& line :
       {std::string("   fx: 4.616e+02\n"), std::string("   k2: 8.228e-02\n"),
        std::string("model_type: PINHOLE\n"), std::string("camera_name: camera\n"),
        std::string("image_height: 480\n")}) {
    TempYaml file("missing");
    file.write(replace(eurocConfigText(), line, ""));
    const std::string message = factoryError(file.path());
    std::string key = line.substr(0, line.find(':'));
    key.erase(0, key.find_first_not_of(' '));
    if (key == "fx") key = "projection_parameters.fx";
    if (key == "k2") key = "distortion_parameters.k2";
    EXPECT_NE(message.find("'" + key + "'"), std::string::npos) << message;
    EXPECT_NE(message.find("missing"), std::string::npos) << message;
  }
}

TEST(CameraFactory, OutOfRangeValuesAreNamed) {
  struct Case {
    std::string from, to, key;
  };
  for (const Case& c : {Case{"fx: 4.616e+02", "fx: -4.616e+02", "projection_parameters.fx"},
                        Case{"fy: 4.603e+02", "fy: 0", "projection_parameters.fy"},
                        Case{"image_width: 752", "image_width: 0", "image_width"},
                        Case{"image_height: 480", "image_height: 480.5", "image_height"},
                        Case{"cx: 3.630e+02", "cx: \"363\"", "projection_parameters.cx"},
                        Case{"camera_name: camera", "camera_name: 7", "camera_name"}}) {
    TempYaml file("range");
    file.write(replace(eurocConfigText(), c.from, c.to));
    const std::string message = factoryError(file.path());
    EXPECT_NE(message.find("'" + c.key + "'"), std::string::npos) << c.to << ": " << message;
  }
  TempYaml mei("mei_xi");
  mei.write(
      "%YAML:1.0\nmodel_type: MEI\ncamera_name: camera\nimage_width: 752\nimage_height: 480\n"
      "mirror_parameters:\n   xi: -0.5\ndistortion_parameters:\n   k1: 0\n   k2: 0\n"
      "   p1: 0\n   p2: 0\nprojection_parameters:\n   gamma1: 560\n   gamma2: 555\n"
      "   u0: 375.2\n   v0: 241.7\n");
  const std::string message = factoryError(mei.path());
  EXPECT_NE(message.find("'mirror_parameters.xi'"), std::string::npos) << message;
  EXPECT_NE(message.find("-0.5"), std::string::npos) << message;
}

TEST(CameraFactory, ConfigReaderOverloadAndMissingFile) {
  TempYaml file("reader");
  file.write(eurocConfigText());
  const ConfigReader reader(file.path());
  EXPECT_EQ(cameraFromConfig(reader)->modelType(), ModelType::kPinhole);
  EXPECT_THROW(cameraFromYaml(file.path() + ".does_not_exist"), ConfigError);
}

TEST(CameraFactory, WriteYamlToAnUnwritablePathThrows) {
  const PinholeCamera camera(vins_test::eurocCam0Params());
  EXPECT_THROW(camera.writeYaml("/nonexistent_folder_for_vins_tests/cam.yaml"), std::runtime_error);
}

}  // namespace
}  // namespace vins::camera_models
