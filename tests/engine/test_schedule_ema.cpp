#include "catch_torch.hpp"

#include <cmath>

#include "omnidist/engine/ema.hpp"
#include "omnidist/engine/optimizer.hpp"
#include "omnidist/engine/schedule.hpp"

using namespace omnidist::engine;

TEST_CASE("LR, momentum and accumulation at chosen iterations", "[engine][schedule]") {
  ScheduleOptions o;  // lr0 0.01, lrf 0.1, momentum 0.937, warmup 3 epochs / 1000 iters
  o.epochs = 10;
  Schedule s(o, 100);
  CHECK(s.warmup_iters() == 1000);  // max(3·100, 1000)
  CHECK(s.lr_factor(0) == Approx(1.0));
  CHECK(s.lr_factor(5) == Approx(0.55));                                   // (1−cos(π/2))/2·(0.1−1)+1
  CHECK(s.lr_factor(10) == Approx(0.1));
  auto a = s.at(0, 0);
  CHECK(a.lr[kBias] == Approx(0.1));
  CHECK(a.lr[kDecay] == Approx(0.0));
  CHECK(a.momentum == Approx(0.8));
  CHECK(a.accumulate == 1);
  auto b = s.at(0, 500);
  CHECK(b.lr[kBias] == Approx(0.055));   // halfway from 0.1 to 0.01
  CHECK(b.lr[kNoDecay] == Approx(0.005));
  CHECK(b.momentum == Approx(0.8685));
  CHECK(b.accumulate == 2);              // round-half-even(2.5), as numpy
  auto c = s.at(5, 750);
  CHECK(c.lr[kDecay] == Approx(0.75 * 0.01 * 0.55));
  auto d = s.at(9, 1500);                // after warmup
  CHECK(d.lr[kBias] == Approx(0.01 * s.lr_factor(9)));
  CHECK(d.momentum == Approx(0.937));
  CHECK(d.accumulate == 4);              // 64 / 16
  o.kind = "linear";
  Schedule l(o, 100);
  CHECK(l.lr_factor(9) == Approx(0.1));  // (1 − 9/9)·0.9 + 0.1
  CHECK(l.lr_factor(0) == Approx(1.0));
  o.warmup_epochs = 20;
  CHECK(Schedule(o, 100).warmup_iters() == 2000);
  o.kind = "step";
  CHECK_THROWS(Schedule(o, 100));
}

TEST_CASE("EMA update follows the YOLOv7 formula", "[engine][ema]") {
  torch::manual_seed(0);
  torch::nn::Linear lin(3, 2);
  ModelEma ema(lin->clone(), 0.9999, 2000);
  auto before = lin->weight.detach().clone();
  {
    torch::NoGradGuard ng;
    lin->weight.add_(1.0);
  }
  ema.update(*lin);
  double d = 0.9999 * (1 - std::exp(-1.0 / 2000));
  CHECK(ema.decay_at(1) == Approx(d));
  auto ew = ema.module()->named_parameters()["weight"];
  CHECK(torch::allclose(ew, before * d + (before + 1) * (1 - d), 1e-6, 1e-6));
  CHECK(ema.updates() == 1);
  CHECK(ema.decay_at(100000) == Approx(0.9999).epsilon(1e-6));
}

TEST_CASE("optimizer groups: BN and implicit no decay, biases apart", "[engine][optim]") {
  struct Net : torch::nn::Module {
    Net() {
      conv = register_module("conv", torch::nn::Conv2d(torch::nn::Conv2dOptions(3, 4, 3).bias(false)));
      bn = register_module("bn", torch::nn::BatchNorm2d(4));
      head = register_module("head", torch::nn::Conv2d(4, 2, 1));
      implicit = register_parameter("implicit", torch::zeros({1, 4, 1, 1}));
    }
    torch::nn::Conv2d conv{nullptr}, head{nullptr};
    torch::nn::BatchNorm2d bn{nullptr};
    torch::Tensor implicit;
  } net;
  GroupCounts c;
  auto g = parameter_groups(net, &c);
  CHECK(c.no_decay == 2);  // bn.weight, implicit
  CHECK(c.decay == 2);     // conv.weight, head.weight
  CHECK(c.bias == 2);      // bn.bias, head.bias
  OptimizerOptions oo;
  auto opt = make_optimizer(net, oo);
  REQUIRE(opt->param_groups().size() == 3);
  auto& sgd1 = static_cast<torch::optim::SGDOptions&>(opt->param_groups()[1].options());
  CHECK(sgd1.weight_decay() == Approx(5e-4));
  CHECK(sgd1.nesterov());
  auto& sgd0 = static_cast<torch::optim::SGDOptions&>(opt->param_groups()[0].options());
  CHECK(sgd0.weight_decay() == 0.0);
  double lr[3] = {0.1, 0.2, 0.3};
  set_lr_momentum(*opt, lr, 0.85);
  CHECK(get_lr(*opt, 2) == Approx(0.3));
  CHECK(static_cast<torch::optim::SGDOptions&>(opt->param_groups()[2].options()).momentum() == Approx(0.85));
}
