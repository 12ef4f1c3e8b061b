// The trainer's per-epoch records: the metrics store and the best-fitness
// tracker (its checkpoint round trip, and checkpoints written before it).
#include "catch_torch.hpp"

#include "omnidist/engine/best_fitness.hpp"
#include "omnidist/engine/epoch_metrics.hpp"
#include "omnidist/model/checkpoint.hpp"

using namespace omnidist::engine;

TEST_CASE("EpochMetrics keeps first-put order and replaces a key in place", "[engine][metrics]") {
  EpochMetrics m;
  m.put("epoch", 3);
  m.put({{"train/box", 0.5}, {"train/total", 0.9}});
  m.put("epoch", 4);
  REQUIRE(m.values().size() == 3);
  CHECK(m.values()[0].first == "epoch");
  CHECK(m.values()[0].second == 4);
  CHECK(m.values()[2].first == "train/total");
  CHECK(m.get("train/box") == 0.5);
  CHECK_FALSE(m.get("fitness").has_value());
  m.clear();
  CHECK(m.values().empty());
}

TEST_CASE("BestFitness tracks the best, the patience count, and round-trips a checkpoint", "[engine][fitness]") {
  BestFitness b;
  CHECK(b.epoch() == -1);
  b.update(0, 0.1);
  CHECK(b.improved());
  b.update(1, 0.1);  // equal is no improvement
  CHECK_FALSE(b.improved());
  b.update(2, 0.05);
  CHECK(b.epochs_without_improvement() == 2);
  CHECK(b.epoch() == 0);
  b.update(3, 0.3);
  CHECK(b.improved());
  CHECK(b.epochs_without_improvement() == 0);
  b.update(4, 0.2);

  omnidist::model::Checkpoint c;
  c.epoch = 5;
  b.save(c);
  CHECK(c.scalars.at("best_fitness") == 0.3);
  CHECK(c.scalars.at("best_epoch") == 3);
  CHECK(c.scalars.at("epochs_without_improvement") == 1);
  BestFitness r;
  r.load(c);
  CHECK(r.fitness() == 0.3);
  CHECK(r.epoch() == 3);
  CHECK(r.epochs_without_improvement() == 1);
  CHECK_FALSE(r.improved());

  SECTION("a checkpoint without the patience count derives it from best_epoch") {
    c.scalars.erase("epochs_without_improvement");
    r.load(c);
    CHECK(r.epochs_without_improvement() == 1);  // epoch 4 only
  }
  SECTION("a checkpoint without any of it starts with no best") {
    c.scalars.clear();
    r.load(c);
    CHECK(r.epoch() == -1);
    CHECK(r.fitness() == BestFitness::kNone);
    CHECK(r.epochs_without_improvement() == 0);
    r.update(5, -1e9);
    CHECK(r.improved());
  }
}

TEST_CASE("BestFitness breaks a tie by a strictly lower validation loss and saves it", "[engine][fitness]") {
  BestFitness b;
  b.update(0, 0.2, 0.5);
  b.update(1, 0.2, 0.4);  // the held fine-tune: same metrics, the new rows' loss fell
  CHECK(b.improved());
  CHECK(b.epoch() == 1);
  b.update(2, 0.2, 0.4);  // equal loss: no improvement
  CHECK_FALSE(b.improved());
  b.update(3, 0.2);  // no loss (NaN): the fitness alone decides, as YOLOv7
  CHECK_FALSE(b.improved());
  b.update(4, 0.1, 0.01);  // a lower fitness never wins on loss
  CHECK_FALSE(b.improved());
  CHECK(b.epochs_without_improvement() == 3);
  omnidist::model::Checkpoint c;
  b.save(c);
  CHECK(c.scalars.at("best_val_loss") == 0.4);
  BestFitness r;
  r.load(c);
  CHECK(r.val_loss() == 0.4);
  r.update(5, 0.2, 0.3);
  CHECK(r.improved());
  SECTION("without best_val_loss a tie is no improvement") {
    c.scalars.erase("best_val_loss");
    BestFitness o;
    o.load(c);
    o.update(5, 0.2, 0.3);
    CHECK_FALSE(o.improved());
  }
}
