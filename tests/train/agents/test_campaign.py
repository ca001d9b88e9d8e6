"""The campaign's second-generation jobs and its --first selection."""

import itertools
import json

from train.agents import campaign
from train.agents.campaign import DEEP_STEPS, JOBS, SEEDS, SHORT, Job, deep_job


def _run_of(job: Job) -> tuple:
    """What a job trains, but for its recipe variant: algorithm, id, seed, length, backend, env kwargs."""
    return job.algo, job.env, job.seed, job.timesteps, job.backend, job.env_kwargs


def test_every_id_has_three_seeds_of_sac_td3_and_ppo_with_each_id_first_seed_early():
    names = [j.name for j in JOBS]
    for algo in ("sac", "td3", "ppo"):
        for env in SHORT:
            for seed in SEEDS:
                job = deep_job(algo, env, seed)
                assert job in JOBS and job.timesteps == DEEP_STEPS[algo]
                assert ("--backend" in job.command(campaign.ROOT)) == (algo != "ppo")  # SAC and TD3 by sbx
    last_first_seed = max(names.index(deep_job(a, e, 0).name) for a in ("sac", "td3", "ppo") for e in SHORT)
    first_second_seed = min(names.index(deep_job(a, e, 1).name) for a in ("sac", "td3", "ppo") for e in SHORT)
    assert last_first_seed < first_second_seed


def test_a_job_command_carries_its_hyperparameters():
    job = Job("x", "sac", "HypersonicActuatorFault-v0", 0, 100, backend="jax", hyperparams={"gradient_steps": 8})
    cmd = job.command(campaign.ROOT)
    assert cmd[cmd.index("--backend") + 1] == "jax"
    assert json.loads(cmd[cmd.index("--hyperparams") + 1]) == {"gradient_steps": 8}


def test_first_runs_only_the_first_job_not_done(tmp_path, monkeypatch):
    jobs = [Job(f"j{i}", "sac", "HypersonicActuatorFault-v0", 0, 100) for i in range(3)]
    (tmp_path / "j0").mkdir()
    (tmp_path / "j0" / "config.json").write_text(json.dumps({"num_timesteps": 100}))
    ran = []
    monkeypatch.setattr(campaign, "JOBS", jobs)
    monkeypatch.setattr(campaign, "run", lambda todo, workers, root: ran.extend(j.name for j in todo))
    campaign.main(["--first", "--root", str(tmp_path)])
    assert ran == ["j1"]


def test_start_from_copies_a_finished_run_once_and_refuses_an_unfinished_one(tmp_path):
    import pytest

    source = tmp_path / "a"
    (source / "checkpoints").mkdir(parents=True)
    (source / "checkpoints" / "model_100_steps.zip").write_bytes(b"zip")
    (source / "config.json").write_text(json.dumps({"n_timesteps": 100, "num_timesteps": 100}))
    job = Job("b", "sac", "HypersonicActuatorFault-v0", 0, 200, start_from="a")
    campaign._start_from(job, tmp_path)
    assert (tmp_path / "b" / "checkpoints" / "model_100_steps.zip").read_bytes() == b"zip"
    (tmp_path / "b" / "config.json").write_text(json.dumps({"n_timesteps": 200, "num_timesteps": 150}))
    campaign._start_from(job, tmp_path)  # already started: left alone
    assert json.loads((tmp_path / "b" / "config.json").read_text())["num_timesteps"] == 150
    (source / "config.json").write_text(json.dumps({"n_timesteps": 100, "num_timesteps": 40}))
    with pytest.raises(ValueError, match="start_from='a'.*not a finished run"):
        campaign._start_from(Job("c", "sac", "HypersonicActuatorFault-v0", 0, 200, start_from="a"), tmp_path)


def test_the_td3_observation_ablation_differs_from_the_recipe_only_by_the_reference_acceleration():
    by_name = {j.name: j for j in JOBS}
    for env, seed in itertools.product(SHORT, SEEDS):
        recipe = deep_job("td3", env, seed)
        ablation = by_name[f"ablation_v2_td3_noacc_{SHORT[env]}_s{seed}"]
        assert ablation.env == env and ablation.seed == seed
        cmd = ablation.command(campaign.ROOT)
        assert json.loads(cmd[cmd.index("--env-kwargs") + 1]) == {"reference_acceleration": False}
        assert (ablation.algo, ablation.timesteps, ablation.backend, ablation.hyperparams) == (
            recipe.algo,
            recipe.timesteps,
            recipe.backend,
            recipe.hyperparams,
        )


def test_crossq_trains_on_from_its_speed_run_to_the_sac_budget():
    by_name = {j.name: j for j in JOBS}
    longer = by_name[f"ablation_v2_crossq_1m_{SHORT[campaign.SPEED_ENV]}_s0"]
    first = by_name[longer.start_from]
    assert (first.algo, first.timesteps) == ("crossq", campaign.SPEED_STEPS)
    assert (longer.algo, longer.backend, longer.timesteps) == ("crossq", "jax", DEEP_STEPS["sac"])
    assert [j.name for j in JOBS].index(first.name) < [j.name for j in JOBS].index(longer.name)


def test_crossq_has_seeds_one_and_two_from_scratch_at_the_same_budget():
    by_name = {j.name: j for j in JOBS}
    seed0 = by_name[f"ablation_v2_crossq_1m_{SHORT[campaign.SPEED_ENV]}_s0"]
    for seed in SEEDS[1:]:
        job = by_name[f"ablation_v2_crossq_1m_{SHORT[campaign.SPEED_ENV]}_s{seed}"]
        assert job.start_from is None and job.seed == seed
        assert (job.algo, job.env, job.backend, job.timesteps, job.hyperparams) == (
            seed0.algo,
            seed0.env,
            seed0.backend,
            seed0.timesteps,
            seed0.hyperparams,
        )


def test_the_dead_reckoning_td3_is_the_noacc_recipe_observing_the_observer_on_the_sensor_ids():
    by_name = {j.name: j for j in JOBS}
    for env, seed in itertools.product(SHORT, SEEDS):
        name = f"td3_dr_{SHORT[env]}_s{seed}"
        if "Sensor" not in env:
            assert name not in by_name
            continue
        job, recipe = by_name[name], by_name[f"ablation_v2_td3_noacc_{SHORT[env]}_s{seed}"]
        cmd = job.command(campaign.ROOT)
        assert "--dead-reckoning" in cmd and "--dead-reckoning" not in recipe.command(campaign.ROOT)
        assert cmd[:2] == recipe.command(campaign.ROOT)[:2]
        assert _run_of(job) == _run_of(recipe) and job.hyperparams == recipe.hyperparams


def test_the_episode_length_ablation_differs_from_the_noacc_recipe_only_by_the_training_episode():
    by_name = {j.name: j for j in JOBS}
    for env, seed in itertools.product(("HypersonicSensorFault-v0", "HypersonicActuatorFault-v0"), SEEDS):
        job, recipe = (
            by_name[f"ablation_v2_td3_noacc_episode100_{SHORT[env]}_s{seed}"],
            by_name[f"ablation_v2_td3_noacc_{SHORT[env]}_s{seed}"],
        )
        (wrapper,) = job.hyperparams["env_wrapper"]
        assert wrapper[campaign.TRAINING_WRAPPER]["episode_s"] == 100.0
        target = "sensor" if "Sensor" in env else "actuator"
        assert wrapper[campaign.TRAINING_WRAPPER]["target"] == target
        assert _run_of(job) == _run_of(recipe)
        # the recipe file's wrapper for the id is the same but for the length (60 s on the rigid ids)
        from train.agents.sb3 import TrainArgs, load_hyperparams

        (base,) = load_hyperparams(TrainArgs(algo="td3", env=env))["env_wrapper"]
        assert base[campaign.TRAINING_WRAPPER] == {"target": target, "episode_s": 60.0}


def test_the_dead_reckoning_td3_with_100_s_episodes_is_the_two_changes_together():
    by_name = {j.name: j for j in JOBS}
    for seed in SEEDS:
        both = by_name[f"td3_dr_episode100_rigid_sensor_s{seed}"]
        observer, longer = (
            by_name[f"td3_dr_rigid_sensor_s{seed}"],
            by_name[f"ablation_v2_td3_noacc_episode100_rigid_sensor_s{seed}"],
        )
        assert both.dead_reckoning and both.hyperparams == longer.hyperparams
        assert _run_of(both) == _run_of(observer)


def test_the_first_generation_ppo_jobs_observe_no_reference_acceleration():
    by_name = {j.name: j for j in JOBS}
    for env, seed in itertools.product(SHORT, SEEDS):
        first = by_name[f"ppo_{SHORT[env]}_s{seed}"]
        cmd = first.command(campaign.ROOT)
        assert json.loads(cmd[cmd.index("--env-kwargs") + 1]) == {"reference_acceleration": False}
        assert "--env-kwargs" not in deep_job("ppo", env, seed).command(campaign.ROOT)


def test_the_longer_ppo_runs_continue_every_ppo_seed_after_it():
    names = [j.name for j in JOBS]
    by_name = {j.name: j for j in JOBS}
    for env, seed in itertools.product(SHORT, SEEDS):
        recipe = deep_job("ppo", env, seed)
        longer = by_name[f"ppo_v2_5m_{SHORT[env]}_s{seed}"]
        assert longer.start_from == recipe.name and names.index(recipe.name) < names.index(longer.name)
        assert longer.timesteps == campaign.PPO_LONGER_STEPS > recipe.timesteps
        assert _run_of(longer)[:3] == _run_of(recipe)[:3] and longer.hyperparams == recipe.hyperparams


def test_the_ppo_recipe_checks_differ_from_the_recipe_only_by_their_hyperparameters():
    by_name = {j.name: j for j in JOBS}
    recipe = deep_job("ppo", campaign.SPEED_ENV, 0)
    for variant, hyperparams in campaign.PPO_CHECKS.items():
        check = by_name[f"ablation_v2_ppo_{variant}_{SHORT[campaign.SPEED_ENV]}_s0"]
        assert _run_of(check) == _run_of(recipe) and check.hyperparams == hyperparams != {}


def test_the_wide_ppo_recipe_has_three_seeds_on_every_id_its_check_being_one():
    by_name = {j.name: j for j in JOBS}
    for env, seed in itertools.product(SHORT, SEEDS):
        job = campaign.ppo_wide_job(env, seed)
        assert by_name[job.name] == job and job.hyperparams == campaign.PPO_CHECKS["wide"]
        assert _run_of(job) == _run_of(deep_job("ppo", env, seed))
    assert campaign.ppo_wide_job(campaign.SPEED_ENV, 0).name.startswith("ablation_v2_ppo_wide_")


def test_the_rigid_sensor_ppo_seeds_train_on_from_their_5m_copies():
    by_name = {j.name: j for j in JOBS}
    for seed in SEEDS:
        longest = by_name[f"ppo_v2_8m_rigid_sensor_s{seed}"]
        assert longest.start_from == f"ppo_v2_5m_rigid_sensor_s{seed}"
        assert longest.timesteps == campaign.PPO_LONGEST_STEPS > campaign.PPO_LONGER_STEPS
