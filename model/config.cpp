#include "model/config.h"

#include "model/io/array.h"

#include <nlohmann/json.hpp>

namespace haptic {

void ModelConfig::validate() const {
  auto need = [](bool ok, const std::string& what) {
    if (!ok) throw InputError("model configuration: " + what);
  };
  need(vit.embed_dim > 0 && vit.depth > 0 && vit.mlp_dim > 0, "ViT sizes must be positive");
  need(vit.num_heads > 0 && vit.embed_dim % vit.num_heads == 0,
       "vit.num_heads=" + std::to_string(vit.num_heads) + " must divide vit.embed_dim=" +
           std::to_string(vit.embed_dim));
  need(vit.patch > 0 && vit.grid_h() > 0 && vit.grid_w() > 0, "ViT patch grid is empty");
  need(vit.crop_col0 >= 0 && vit.crop_col0 + vit.img_w <= image_size,
       "vit.crop_col0 + vit.img_w exceeds image_size");
  need(vit.img_h == image_size, "vit.img_h must equal image_size");
  need(dec.dim > 0 && dec.depth > 0 && dec.heads > 0 && dec.dim_head > 0 && dec.mlp_dim > 0,
       "decoder sizes must be positive");
  need(dec.context_dim == vit.embed_dim,
       "dec.context_dim=" + std::to_string(dec.context_dim) + " must equal vit.embed_dim=" +
           std::to_string(vit.embed_dim));
  need(dec.dim % 2 == 0, "dec.dim must be even (sin/cos frame encoding)");
  need(dec.num_frames >= 1 && dec.num_frames <= dec.pos_table_len,
       "dec.num_frames must be in 1..pos_table_len");
  need(dec.npose % 6 == 0 && dec.npose > 0, "dec.npose must be a multiple of 6");
  need(dec.ncam == 3, "dec.ncam must be 3");
  need(dec.aux_dim >= 1, "dec.aux_dim must be >= 1");
}

void to_json(nlohmann::json& j, const ModelConfig& c) {
  j = nlohmann::json{
      {"vit",
       {{"embed_dim", c.vit.embed_dim}, {"depth", c.vit.depth}, {"num_heads", c.vit.num_heads},
        {"mlp_dim", c.vit.mlp_dim}, {"patch", c.vit.patch}, {"pad", c.vit.pad},
        {"img_h", c.vit.img_h}, {"img_w", c.vit.img_w}, {"crop_col0", c.vit.crop_col0},
        {"ln_eps", c.vit.ln_eps}}},
      {"decoder",
       {{"dim", c.dec.dim}, {"depth", c.dec.depth}, {"heads", c.dec.heads},
        {"dim_head", c.dec.dim_head}, {"mlp_dim", c.dec.mlp_dim},
        {"context_dim", c.dec.context_dim}, {"num_frames", c.dec.num_frames},
        {"pos_table_len", c.dec.pos_table_len}, {"npose", c.dec.npose},
        {"nbetas", c.dec.nbetas}, {"ncam", c.dec.ncam}, {"aux_dim", c.dec.aux_dim},
        {"ln_eps", c.dec.ln_eps}}},
      {"focal_length", c.focal_length},
      {"image_size", c.image_size}};
}

void from_json(const nlohmann::json& j, ModelConfig& c) {
  ModelConfig d;  // absent keys keep the released model's values
  auto get = [](const nlohmann::json& o, const char* k, auto& dst) {
    if (o.contains(k)) o.at(k).get_to(dst);
  };
  if (j.contains("vit")) {
    const auto& v = j.at("vit");
    get(v, "embed_dim", d.vit.embed_dim); get(v, "depth", d.vit.depth);
    get(v, "num_heads", d.vit.num_heads); get(v, "mlp_dim", d.vit.mlp_dim);
    get(v, "patch", d.vit.patch); get(v, "pad", d.vit.pad); get(v, "img_h", d.vit.img_h);
    get(v, "img_w", d.vit.img_w); get(v, "crop_col0", d.vit.crop_col0);
    get(v, "ln_eps", d.vit.ln_eps);
  }
  if (j.contains("decoder")) {
    const auto& v = j.at("decoder");
    get(v, "dim", d.dec.dim); get(v, "depth", d.dec.depth); get(v, "heads", d.dec.heads);
    get(v, "dim_head", d.dec.dim_head); get(v, "mlp_dim", d.dec.mlp_dim);
    get(v, "context_dim", d.dec.context_dim); get(v, "num_frames", d.dec.num_frames);
    get(v, "pos_table_len", d.dec.pos_table_len); get(v, "npose", d.dec.npose);
    get(v, "nbetas", d.dec.nbetas); get(v, "ncam", d.dec.ncam); get(v, "aux_dim", d.dec.aux_dim);
    get(v, "ln_eps", d.dec.ln_eps);
  }
  get(j, "focal_length", d.focal_length);
  get(j, "image_size", d.image_size);
  c = d;
}

std::string config_to_string(const ModelConfig& c) { return nlohmann::json(c).dump(); }

ModelConfig config_from_string(const std::string& s, const std::string& where) {
  try {
    ModelConfig c = nlohmann::json::parse(s).get<ModelConfig>();
    c.validate();
    return c;
  } catch (const nlohmann::json::exception& e) {
    throw InputError(where + ": model configuration is not valid JSON of the expected form (" +
                     e.what() + ")");
  } catch (const InputError& e) {
    throw InputError(where + ": " + e.what());
  }
}

}  // namespace haptic
