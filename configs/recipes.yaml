# The benchmark's learned recipes: a train.py config and its training seeds, one network per seed
# (agents/benchmark/recipe_record.py, docs/benchmark.md "Recipes over training seeds").
# Each member must be the config with only train.seed changed (checked when the recipe is scored); the released
# agent among them is the recipe's released network. Train the members with
#   python tune.py --seeds 0-4 --config configs/ppo.yaml --out runs/recipe-ppo
# (SAC: one seed at a time, python train.py --config configs/sac.yaml --set train.seed=K --runs-dir runs/recipe-sac
# --name seed-K, which is faster on 2 cores than two trials at a time)
# and ship them with geosk-release RUN --recipe NAME (agents/released/recipes/NAME/seed-K/).
ppo-recipe:
  description: PPO, configs/ppo.yaml (4 M steps), training seeds 0-4
  config: ppo.yaml
  members:
    - agents/released/recipes/ppo-recipe/seed-0
    - agents/released/recipes/ppo-recipe/seed-1
    - ppo                                        # seed 2, the released PPO
    - agents/released/recipes/ppo-recipe/seed-3
    - agents/released/recipes/ppo-recipe/seed-4
sac-recipe:
  description: SAC, configs/sac.yaml (500 000 steps), training seeds 0-4
  config: sac.yaml
  members:
    - agents/released/recipes/sac-recipe/seed-0
    - agents/released/recipes/sac-recipe/seed-1
    - sac                                        # seed 2, the released SAC
    - agents/released/recipes/sac-recipe/seed-3
    - agents/released/recipes/sac-recipe/seed-4
