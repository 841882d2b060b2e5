#include <algorithm>
#include <cctype>
#include <stdexcept>

#include "vins/camera_models/camera.h"
#include "vins/camera_models/kannala_brandt_camera.h"
#include "vins/camera_models/mei_camera.h"
#include "vins/camera_models/pinhole_camera.h"
#include "vins/common/config_reader.h"

namespace vins::camera_models {
namespace {

constexpr ModelType kAllModels[] = {ModelType::kPinhole, ModelType::kKannalaBrandt,
                                    ModelType::kMei};

std::string upper(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(),
                 [](unsigned char c) { return static_cast<char>(std::toupper(c)); });
  return s;
}

/// Builds a model from its parameter struct, turning a constructor's std::invalid_argument (a
/// combination of values the reader could not check key by key) into a ConfigError.
template <typename Model, typename Params>
CameraPtr build(const ConfigReader& reader, const Params& params) {
  try {
    return std::make_shared<const Model>(params);
  } catch (const std::invalid_argument& e) {
    throw ConfigError(reader.path() + ": " + e.what());
  }
}

}  // namespace

std::string modelTypeName(ModelType type) {
  switch (type) {
    case ModelType::kPinhole:
      return "PINHOLE";
    case ModelType::kKannalaBrandt:
      return "KANNALA_BRANDT";
    case ModelType::kMei:
      return "MEI";
  }
  throw std::invalid_argument("modelTypeName: invalid ModelType " +
                              std::to_string(static_cast<int>(type)));
}

std::optional<ModelType> modelTypeFromName(const std::string& name) {
  const std::string key = upper(name);
  for (ModelType type : kAllModels) {
    if (modelTypeName(type) == key) return type;
  }
  return std::nullopt;
}

CameraPtr cameraFromConfig(const ConfigReader& reader) {
  const std::string model_name = reader.getString("model_type");
  const std::optional<ModelType> type = modelTypeFromName(model_name);
  if (!type) {
    std::string accepted;
    for (ModelType t : kAllModels) accepted += (accepted.empty() ? "" : ", ") + modelTypeName(t);
    throw reader.error("model_type",
                       "unknown camera model '" + model_name + "'; accepted: " + accepted);
  }
  const std::string camera_name = reader.getString("camera_name");
  const int image_width = reader.getInt("image_width", 1);
  const int image_height = reader.getInt("image_height", 1);

  switch (*type) {
    case ModelType::kPinhole: {
      PinholeParams p;
      p.camera_name = camera_name;
      p.image_width = image_width;
      p.image_height = image_height;
      p.k1 = reader.getDouble("distortion_parameters.k1");
      p.k2 = reader.getDouble("distortion_parameters.k2");
      p.p1 = reader.getDouble("distortion_parameters.p1");
      p.p2 = reader.getDouble("distortion_parameters.p2");
      p.fx = reader.getPositiveDouble("projection_parameters.fx");
      p.fy = reader.getPositiveDouble("projection_parameters.fy");
      p.cx = reader.getDouble("projection_parameters.cx");
      p.cy = reader.getDouble("projection_parameters.cy");
      return build<PinholeCamera>(reader, p);
    }
    case ModelType::kKannalaBrandt: {
      KannalaBrandtParams p;
      p.camera_name = camera_name;
      p.image_width = image_width;
      p.image_height = image_height;
      p.k2 = reader.getDouble("projection_parameters.k2");
      p.k3 = reader.getDouble("projection_parameters.k3");
      p.k4 = reader.getDouble("projection_parameters.k4");
      p.k5 = reader.getDouble("projection_parameters.k5");
      p.mu = reader.getPositiveDouble("projection_parameters.mu");
      p.mv = reader.getPositiveDouble("projection_parameters.mv");
      p.u0 = reader.getDouble("projection_parameters.u0");
      p.v0 = reader.getDouble("projection_parameters.v0");
      return build<KannalaBrandtCamera>(reader, p);
    }
    case ModelType::kMei: {
      MeiParams p;
      p.camera_name = camera_name;
      p.image_width = image_width;
      p.image_height = image_height;
      p.xi = reader.getDouble("mirror_parameters.xi", 0.0);
      p.k1 = reader.getDouble("distortion_parameters.k1");
      p.k2 = reader.getDouble("distortion_parameters.k2");
      p.p1 = reader.getDouble("distortion_parameters.p1");
      p.p2 = reader.getDouble("distortion_parameters.p2");
      p.gamma1 = reader.getPositiveDouble("projection_parameters.gamma1");
      p.gamma2 = reader.getPositiveDouble("projection_parameters.gamma2");
      p.u0 = reader.getDouble("projection_parameters.u0");
      p.v0 = reader.getDouble("projection_parameters.v0");
      return build<MeiCamera>(reader, p);
    }
  }
  throw reader.error("model_type", "unhandled camera model '" + model_name + "'");
}

CameraPtr cameraFromYaml(const std::string& path) { return cameraFromConfig(ConfigReader(path)); }

}  // namespace vins::camera_models
