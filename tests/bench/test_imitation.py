"""The imitation bench's machinery on a tiny budget: its tutors, its protocols, its bookkeeping.

The bench's figures are only worth something if the tutors are as good as it says, every learner is
taught exactly the tutor's labels, and the labels are counted as they were given.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

from bench import imitation as im
from sim.experiments import rover

TESTS = 2
TEST_SEEDS = range(im.TEST_SEED0, im.TEST_SEED0 + TESTS)


def tutor_episodes(name: str) -> list[im.Episode]:
    task = im.GYM_TASKS[name]
    env = gym.make(task.env_id)
    return [im.run_episode(env, task, s, lambda state, _x: task.tutor(state)) for s in TEST_SEEDS]


def test_the_cartpole_tutor_keeps_the_pole_up_for_the_whole_500_steps():
    assert [e.steps for e in tutor_episodes("cartpole")] == [500] * TESTS


def test_the_mountain_car_tutor_reaches_the_goal_in_about_120_steps():
    episodes = tutor_episodes("mountaincar")
    assert all(e.terminated and 100 <= e.steps <= 140 for e in episodes), episodes


def test_the_pendulum_tutor_swings_up_and_holds_the_top():
    episodes = tutor_episodes("pendulum")
    assert all(e.total > -250 for e in episodes), episodes
    assert all(e.steps == 200 for e in episodes)


def test_the_observations_follow_the_variant_and_are_the_same_for_everyone():
    state = np.array([-0.5, 0.01])
    noisy, absent = im.GYM_TASKS["mountaincar-noise"], im.GYM_TASKS["mountaincar-absent"]
    x = noisy.observe(state, np.random.default_rng(0))
    assert set(x) == {"position", "velocity", "noise_a", "noise_b"} and all(-1 <= x[k] <= 1 for k in ("noise_a", "noise_b"))
    assert x == noisy.observe(state, np.random.default_rng(0))
    seen = [absent.observe(state, np.random.default_rng(s)) for s in range(400)]
    missing = sum("velocity" not in x for x in seen) / len(seen)
    assert 0.14 < missing < 0.26 and all("position" in x for x in seen)


def test_one_nn_taught_one_mountain_car_demonstration_reaches_the_goal_from_unseen_starts():
    task = im.GYM_TASKS["mountaincar"]
    env = gym.make(task.env_id)
    learner = im.make_nearest(False, task.features, absent=False)
    assert im.teach(learner, im.demonstration(env, task, 0)) > 0
    cell = im.Cell()
    im.evaluate(env, task, learner, TEST_SEEDS, cell)
    assert cell.reached == [True] * TESTS and cell.mean < 200
    assert cell.calls == sum(cell.scores)  # one decision per step, and only the test's own are counted


def test_the_one_nn_classifier_predicts_exactly_as_sklearns_default_one_neighbour():
    from sklearn.neighbors import KNeighborsClassifier

    task = im.GYM_TASKS["cartpole"]
    shown = im.demonstration(gym.make(task.env_id), task, 0)[:200]
    X = np.array([[x[f] for f in task.features] for x, _ in shown])
    y = np.array([a for _, a in shown])
    bench = im.make_nearest(False, task.features, absent=False).model.fit(X, y)
    default = bench.__sklearn_clone__().set_params(knn=KNeighborsClassifier(1)).fit(X, y)
    probes = X[:, None, :] + np.random.default_rng(0).normal(0.0, 0.05, (len(X), 3, 4))
    probes = probes.reshape(-1, 4)
    assert (bench.predict(probes) == default.predict(probes)).all()


class Spy(im.Imitator):
    """Wraps an imitator; records every label it is given with the proposal made just before."""

    name = "spy"

    def __init__(self, inner: im.Imitator) -> None:
        super().__init__()
        self.inner, self.given, self.proposed = inner, [], None

    def _propose(self, x):
        self.proposed = self.inner.propose(x)
        return self.proposed

    def _step(self, x, tutor_action):
        if tutor_action is not None:
            self.given.append((dict(x), tutor_action, self.proposed))
        self.proposed = None
        return self.inner.step(x, tutor_action)

    def size(self) -> int:
        return self.inner.size()


@pytest.mark.parametrize("kind", ["ALEX", "tree", "1-NN", "hoeffding"])
def test_supervision_labels_only_the_steps_where_the_learner_disagrees_and_with_the_tutors_action(kind):
    task = im.GYM_TASKS["mountaincar"]
    env = gym.make(task.env_id)
    spy = Spy(im.gym_learners(task, 0)[kind])
    im.teach(spy, im.demonstration(env, task, 0)[:15])  # a poor start, so that the tutor has to correct
    spy.given.clear()
    corrections, steps = im.corrected_episode(env, task, 51, spy)
    assert 0 < corrections <= steps
    assert len(spy.given) == corrections
    for x, label, proposed in spy.given:
        assert label == (2 if x["velocity"] >= 0 else 0)  # the tutor's action on the true state
        assert proposed != label  # a correction only where the learner's proposal disagreed


def test_the_protocols_count_labels_as_given():
    task = im.GYM_TASKS["mountaincar"]
    result = im.run_gym(task, tests=TESTS, repeats=1, demos=(1, 2), corrections=(1,))
    demo1, demo2, sup = result.rows
    env = gym.make(task.env_id)
    shown = [len(im.demonstration(env, task, j)) for j in (0, 1)]
    for name in im.LEARNERS:
        assert demo1.cells[name].labels == [shown[0]] and demo2.cells[name].labels == [sum(shown)]
        cell = sup.cells[name]
        assert cell.labels == [shown[0] + cell.corrections[0]] and cell.corrections[0] <= 200
        assert len(cell.scores) == TESTS and cell.sizes[0] > 0
    assert sup.cells["1-NN"].sizes == [shown[0] + sup.cells["1-NN"].corrections[0]]  # it stores every label
    assert demo1.tutor.reached == [True] * TESTS
    assert set(demo1.cells["ALEX"].shares()) == {"valid", "validable", "guess", "kept"}
    text = im.report([result])
    assert "mountaincar" in text and "supervised" in text


def test_the_rover_session_takes_other_imitators_through_the_same_phases():
    seed = 0
    tree = im.rover_learners(seed)["tree"]
    session = rover.Session(seed, "human", learners=tree)
    session.demonstrate(60)
    corrections = session.supervise(60)
    assert 0 < corrections <= 60
    assert all(t.labels == 60 + corrections for t in tree.values())
    boxes, unshown = session.autonomy(20)
    assert boxes >= 0 and 0 <= unshown <= 20
    with pytest.raises(ValueError, match="wheels"):
        rover.Session(seed, learners={"left": tree["left"]})


def test_alex_through_the_bench_drives_the_rover_exactly_as_the_experiment_does():
    seed = 1
    wrapped = rover.Session(seed, "collector", learners=im.rover_learners(seed)["ALEX"])
    plain = rover.Session(seed, "collector")
    for s in (wrapped, plain):
        s.demonstrate(80)
        s.supervise(40)
        s.autonomy(40)
    assert wrapped.arena.pose == plain.arena.pose and wrapped.obs == plain.obs


def test_tasks_are_selected_by_name_or_group():
    assert im.select(["rover"]) == ["rover-collector", "rover-human"]
    assert im.select(["mountaincar", "cartpole"]) == ["mountaincar", "cartpole"]
    with pytest.raises(SystemExit):
        im.select(["chess"])


def test_a_regressors_output_is_clipped_into_the_action_range():
    """A tree's leaf is a mean of labels: 100.00000000000007 is no wheel command; the effector gets 100."""
    tree = im.make_tree(True, ["a"], 0, (-100.0, 100.0))
    tree.step({"a": 1.0}, 150.0)  # a label beyond the range, so that the mean is too
    assert tree.propose({"a": 1.0}) == 100.0 and tree.step({"a": 1.0}) == 100.0
    assert im.make_tree(True, ["a"], 0).step({"a": 1.0}, 150.0) == 150.0  # a tutor's label is applied as given


@pytest.mark.filterwarnings("ignore::UserWarning")
def test_on_a_minari_dataset_every_imitator_is_compared_on_held_out_episodes_and_unseen_seeds(tmp_path, monkeypatch):
    minari = pytest.importorskip("minari")
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(tmp_path))
    env = minari.DataCollector(gym.make("CartPole-v1"))
    task = im.GYM_TASKS["cartpole"]
    for seed in range(3):
        state, _ = env.reset(seed=seed)
        while True:
            state, _, terminated, truncated, _ = env.step(task.tutor(state))
            if terminated or truncated:
                break
    env.create_dataset("tests/cartpole-v0", algorithm_name="the bench's cart-pole tutor")
    result = im.run_dataset("tests/cartpole-v0", eval_seeds=TEST_SEEDS)
    assert (result.train, result.held_out, result.names) == (2, 1, ("push",))
    assert set(result.agreement) == set(im.LEARNERS) and all(0 <= a <= 1 for a in result.agreement.values())
    # Held-out agreement: 0.864 here (tree 0.922, 1-NN 0.90): the guess recalls right on every step it
    # decides, the agents grown along the two episodes' stretches on 78-80% of theirs (axis-parallel boxes
    # against the cart-pole's oblique boundary); the agents' own vote, before the recall, agreed on more than
    # 0.9 here but balanced worse on the bench's unseen starts.
    assert result.agreement["ALEX"] > 0.85, result.agreement
    assert all(len(r) == TESTS for r in result.returns.values()) and result.dataset_return == 500.0
    assert result.returns["ALEX"] == [500.0] * TESTS  # taught two of the tutor's episodes, it balances
    report = im.dataset_report(result, TEST_SEEDS)
    assert "ALEX" in report and "1-NN" in report and "held out" in report
