"""The Gymnasium environment and its vector form stepped in Rust."""

import gymnasium as gym
import numpy as np
import omnibot  # noqa: F401  (registers omnibot/Kiwi-v0)
import pytest
from gymnasium.utils.env_checker import check_env

SHORT_EPISODES = """
Scene(
    name: "short-episodes",
    dt_s: 0.001, control_rate_hz: 1000.0, duration_s: 0.02,
    robots: [(reference: Goal(pose: (x: 1.0, y: 0.0, theta: 0.0)))],
)
"""


def test_check_env_passes():
    check_env(gym.make("omnibot/Kiwi-v0").unwrapped, skip_render_check=True)
    check_env(gym.make("omnibot/Kiwi-v0", render_mode="rgb_array").unwrapped)


def test_spaces_and_first_observation():
    env = gym.make("omnibot/Kiwi-v0")
    assert env.action_space.shape == (3,)
    assert np.all(env.action_space.high == 24.0)
    obs, info = env.reset(seed=3)
    assert obs.shape == (12,) and obs.dtype == np.float64
    # At rest at the start, the error is the start-minus-reference pose: the path starts there.
    assert np.allclose(obs[:3], 0.0, atol=1e-9) and np.allclose(obs[3:6], 0.0)
    assert set(info) == {"pose", "reference"}


def test_seeded_resets_repeat_and_randomise_the_start_and_goal():
    env = gym.make("omnibot/Kiwi-v0")
    _, a = env.reset(seed=5)
    _, b = env.reset(seed=5)
    _, c = env.reset(seed=6)
    assert np.array_equal(a["pose"], b["pose"]) and np.array_equal(a["reference"], b["reference"])
    assert not np.array_equal(a["pose"], c["pose"])
    for _ in range(200):
        env.step(env.action_space.sample())
    _, d = env.reset()  # unseeded: goes on from the generator the last seed set
    assert not np.array_equal(d["pose"], c["pose"])
    env2 = gym.make("omnibot/Kiwi-v0")
    env2.reset(seed=6)
    _, d2 = env2.reset()
    assert np.array_equal(d2["pose"], d["pose"])


def test_a_pd_like_policy_earns_more_than_doing_nothing():
    env = gym.make("omnibot/Kiwi-v0")

    def episode(policy):
        obs, _ = env.reset(seed=11)
        total, done = 0.0, False
        while not done:
            obs, r, term, trunc, _ = env.step(policy(obs))
            total += r
            done = term or trunc
        return total

    def pd(obs):
        kp, kd = np.array([800.0, 800.0, 200.0]), np.array([60.0, 60.0, 40.0])
        g = -kp * obs[:3] - kd * (obs[3:6] - obs[6:9])
        bx, by, gt = g
        s = 0.8660254037844386
        return np.array([by + gt, -s * bx - 0.5 * by + gt, s * bx - 0.5 * by + gt])

    idle, driven = episode(lambda o: np.zeros(3)), episode(pd)
    # 10,000 ticks, at most 1 each: the PD keeps within a few cm of the path (its static error
    # against friction costs it); idle scores only while the path is still near the start.
    assert driven > 7000.0 and idle < 4000.0, (idle, driven)


def test_episodes_truncate_at_the_duration_and_terminate_outside_the_arena():
    env = gym.make("omnibot/Kiwi-v0", scene=omnibot.Scene.from_str(SHORT_EPISODES))
    env.reset(seed=1)
    flags = [env.step(np.zeros(3))[2:4] for _ in range(20)]
    assert flags[-1] == (False, True) and all(f == (False, False) for f in flags[:-1])
    env = gym.make(
        "omnibot/Kiwi-v0", arena_half_m=0.7, goal_range_m=0.5, start_range_m=0.0,
        heading_range_rad=0.0,
    )
    env.reset(seed=1)
    for i in range(10_000):
        _, r, term, trunc, _ = env.step(np.array([0.0, -24.0, 24.0]))
        if term or trunc:
            break
    assert term and not trunc and i < 5000


def test_track_episodes_follow_the_scene_reference_from_drawn_phases(scenes):
    env = gym.make(
        "omnibot/Kiwi-v0", scene=scenes / "paper-ellipse.ron", task="track", start_range_m=0.0,
        heading_range_rad=0.0,
    )
    poses = []
    for seed in range(3):
        obs, info = env.reset(seed=seed)
        assert np.allclose(obs[:3], 0.0, atol=1e-12)
        x, y, _ = info["pose"]
        assert abs((x / 0.2) ** 2 + (y / 0.3) ** 2 - 1.0) < 1e-9
        poses.append(info["pose"])
    assert not np.allclose(poses[0], poses[1])


def test_nan_actions_are_refused_not_held_at_zero_volts():
    env = gym.make("omnibot/Kiwi-v0")
    env.reset(seed=0)
    with pytest.raises(ValueError, match="finite voltages"):
        env.step(np.array([0.0, np.nan, 1.0]))
    envs = gym.make_vec("omnibot/Kiwi-v0", num_envs=2, vectorization_mode="vector_entry_point")
    envs.reset(seed=0)
    with pytest.raises(ValueError, match="finite voltages"):
        envs.step(np.array([[0.0, 0.0, 0.0], [np.inf, 0.0, 0.0]]))


def test_render_rgb_array():
    env = gym.make("omnibot/Kiwi-v0", render_mode="rgb_array", width=200, height=100)
    env.reset(seed=0)
    frame = env.render()
    assert frame.shape == (100, 200, 3) and frame.dtype == np.uint8


def test_make_vec_steps_in_rust_with_next_step_autoreset():
    scene = omnibot.Scene.from_str(SHORT_EPISODES)
    venv = gym.make_vec(
        "omnibot/Kiwi-v0", num_envs=4, vectorization_mode="vector_entry_point", scene=scene
    )
    assert isinstance(venv.unwrapped, omnibot.KiwiVectorEnv)
    assert venv.metadata["autoreset_mode"] == gym.vector.AutoresetMode.NEXT_STEP
    obs, _ = venv.reset(seed=100)
    assert obs.shape == (4, 12)
    for _ in range(20):
        obs, rew, term, trunc, _ = venv.step(venv.action_space.sample())
    assert trunc.all() and not term.any()
    obs2, rew, term, trunc, _ = venv.step(venv.action_space.sample())
    assert (rew == 0).all() and not trunc.any() and not term.any()
    assert not np.array_equal(obs2, obs)


def test_one_seed_per_env_gives_equal_episodes_to_equal_seeds():
    venv = gym.make_vec("omnibot/Kiwi-v0", num_envs=3, vectorization_mode="vector_entry_point")
    venv.reset(seed=[7, 7, 9])
    a = np.array([[5.0, -3.0, 1.0]] * 3)
    for _ in range(100):
        obs, *_ = venv.step(a)
    assert np.array_equal(obs[0], obs[1]) and not np.array_equal(obs[0], obs[2])


def test_the_vector_env_equals_single_envs_seeded_alike():
    venv = gym.make_vec("omnibot/Kiwi-v0", num_envs=3, vectorization_mode="vector_entry_point")
    envs = [gym.make("omnibot/Kiwi-v0") for _ in range(3)]
    vobs, _ = venv.reset(seed=40)
    for i, e in enumerate(envs):
        assert np.array_equal(e.reset(seed=40 + i)[0], vobs[i])
    with pytest.raises(ValueError, match="2 seeds for 3"):
        venv.reset(seed=[1, 2])
    vobs, _ = venv.reset(seed=40)
    rng = np.random.default_rng(0)
    for _ in range(300):
        a = rng.uniform(-24, 24, size=(3, 3))
        vobs, vrew, vterm, vtrunc, _ = venv.step(a)
        for i, e in enumerate(envs):
            o, r, te, tr, _ = e.step(a[i])
            assert np.array_equal(o, vobs[i]) and r == vrew[i] and te == vterm[i]


def test_the_vector_env_on_rapier_contact_wheels(scenes):
    venv = gym.make_vec(
        "omnibot/Kiwi-v0", num_envs=2, vectorization_mode="vector_entry_point", plant="rapier"
    )
    venv.reset(seed=1)
    for _ in range(50):
        obs, *_ = venv.step(np.zeros((2, 3)))
    assert np.isfinite(obs).all()


def test_bad_environment_arguments_are_clear():
    with pytest.raises(ValueError, match="task must be"):
        gym.make("omnibot/Kiwi-v0", task="dance")
    with pytest.raises(ValueError, match="arena_half_m"):
        gym.make("omnibot/Kiwi-v0", arena_half_m=-1.0)
    with pytest.raises(ValueError, match="num_envs must be from 1"):
        gym.make_vec("omnibot/Kiwi-v0", num_envs=0, vectorization_mode="vector_entry_point")
    with pytest.raises(ValueError, match="num_envs must be from 1"):
        gym.make_vec("omnibot/Kiwi-v0", num_envs=10**9, vectorization_mode="vector_entry_point")
    with pytest.raises(ValueError, match="render_mode"):
        omnibot.KiwiEnv(render_mode="ansi")
    venv = gym.make_vec("omnibot/Kiwi-v0", num_envs=2, vectorization_mode="vector_entry_point")
    venv.reset(seed=0)
    with pytest.raises(ValueError):
        venv.step(np.zeros((3, 3)))
