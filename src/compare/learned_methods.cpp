// Learned methods of `openmocap compare`: the solver (Eigen SolverModel) and
// the libtorch baselines / ablations, per frame, in batches as `openmocap
// eval` runs them (so the solver's figures match eval's on the same frames).
#include <fmt/format.h>
#include <torch/torch.h>

#include <algorithm>

#include "methods.hpp"
#include "openmocap/core/error.hpp"
#include "openmocap/train/baseline_nets.hpp"
#include "openmocap/train/cpu_runtime.hpp"

namespace omc::compare_detail {
namespace {

class LearnedMethod final : public CompareMethod {
 public:
  LearnedMethod(const std::string& arch, const std::filesystem::path& dir, int batch) : arch_(arch), dir_(dir) {
    batch_ = std::max(1, batch);
    // Solve speed is reported per thread.
    train::configure_cpu_runtime({.threads = 1, .tune_heap = false});
    const auto card_file = model_card_path(dir).string();
    const ModelCard card = ModelCard::from_json(load_json(model_card_path(dir)), card_file);
    const std::string found = train::card_arch(card, card_file);
    if (found != arch)
      throw Error::in_file(card_file, fmt::format("compare: method '{}' expects a model of architecture '{}', this "
                                                  "card is '{}' (use {}=DIR)",
                                                  arch, arch, found, found));
    if (arch == "openmocap") {
      model_ = std::make_unique<SolverModel>(SolverModel::load(dir));
      config_ = model_->config();
    } else {
      nets_ = std::make_unique<train::ArchNets>(train::load_arch_model(dir));
      nets_->train(false);
      config_ = nets_->config;
    }
  }

  const SolverConfig& config() const override { return config_; }

  void solve(const MethodInput& in, std::vector<SolverModel::Output>& out) override {
    out.clear();
    out.reserve(static_cast<size_t>(in.frames));
    const size_t K = static_cast<size_t>(in.markers);
    for (int b0 = 0; b0 < in.frames; b0 += batch_) {
      const int n = std::min(batch_, in.frames - b0);
      const Vec3f* m = in.positions + static_cast<size_t>(b0) * K;
      const std::uint8_t* v = in.visible + static_cast<size_t>(b0) * K;
      if (model_)
        model_->solve_batch(m, v, n, chunk_, ws_);
      else
        train::solve_frames(*nets_, m, v, n, chunk_);
      for (auto& o : chunk_) out.push_back(std::move(o));
    }
  }

  Json info() const override {
    return Json{{"arch", arch_}, {"model", dir_.string()}, {"width", config_.width}, {"depth", config_.depth},
                {"rot_depth", config_.rot_depth}};
  }

 private:
  std::string arch_;
  std::filesystem::path dir_;
  int batch_ = 256;
  SolverConfig config_;
  std::unique_ptr<SolverModel> model_;
  SolverModel::Workspace ws_;
  std::unique_ptr<train::ArchNets> nets_;
  std::vector<SolverModel::Output> chunk_;
};

}  // namespace

std::unique_ptr<CompareMethod> make_learned(const std::string& arch, const MethodSpec& spec,
                                            const MethodSettings& settings) {
  return std::make_unique<LearnedMethod>(arch, model_folder(spec, settings, arch == "openmocap"), settings.batch);
}

}  // namespace omc::compare_detail
