# @package _global_
# The paper's recipe: PPO on the env as it is evaluated, with no training aid (the schema's defaults).
recipe_name: paper
