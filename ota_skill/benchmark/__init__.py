"""The benchmark: the grid of training and evaluation runs behind the leaderboard (`grid`, ``python -m
ota_skill.bench``) and the paper's Viewpoint Occlusion Rate of the tasks' fixed cameras (`vor`, ``python -m
ota_skill.vor``). The GPU check is a package of its own (`ota_skill.gpu_check`)."""
