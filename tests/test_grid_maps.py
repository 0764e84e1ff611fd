"""Grid map files: the shipped case studies, the scaling family, and errors naming line/column."""

import pytest

from deepcsrl.games import GameError, adversary_family_map, load_map, parse_map

GOOD = """name: tiny
layout: |
  ..#
  .T.
labels: |
  {b} {} {}
  {} {c,d} {}
"""


def test_robust_map_is_the_papers():
    grid = load_map("robust")
    assert (grid.rows, grid.cols) == (5, 5)
    assert grid.kinds[0] == "..#.." and all(row == "....." for row in grid.kinds[1:])
    assert [sorted(cell) for cell in grid.labels[0]] == [["b", "d"], ["c", "d"], [], ["b", "d"],
                                                         ["c", "d"]]
    assert all(cell == {"e"} for row in grid.labels[1:3] for cell in row)
    assert [sorted(c) for c in grid.labels[3]] == [["e"], ["e"], [], ["e"], ["e"]]
    assert [sorted(c) for c in grid.labels[4]] == [["e"], ["b", "e"], ["e"], ["c", "e"], ["e"]]


def test_adversary_map_is_the_papers_and_the_family_at_size_5():
    grid = load_map("adversary")
    assert grid.kinds == ("..#..", "T.T.T", "#.#.#", ".....", ".....")
    assert [sorted(c) for c in grid.labels[0]] == [["b", "d"], ["c", "d"], [], ["c", "d"],
                                                   ["b", "d"]]
    assert [sorted(c) for c in grid.labels[3]] == [["c", "e"], [], [], [], ["c", "e"]]
    assert [sorted(c) for c in grid.labels[4]] == [["b", "e"], [], [], [], ["b", "e"]]
    family = adversary_family_map(5)
    assert family.kinds == grid.kinds and family.labels == grid.labels


@pytest.mark.parametrize("size", [10, 20])
def test_family_maps_grow(size):
    grid = adversary_family_map(size)
    assert (grid.rows, grid.cols) == (size, size)
    assert grid.aps == ("b", "c", "d", "e")
    assert sum(row.count("T") for row in grid.kinds) >= 6


def test_good_map_parses():
    grid = parse_map(GOOD)
    assert grid.name == "tiny" and grid.kinds == ("..#", ".T.")
    assert grid.labels[1][1] == {"c", "d"}


def test_label_sets_may_hold_spaces():
    grid = parse_map(GOOD.replace("{c,d}", "{c, d}").replace("{b}", "{ b }"))
    assert grid.labels[1][1] == {"c", "d"} and grid.labels[0][0] == {"b"}


def test_the_adversary_games_reserved_proposition_is_refused_on_a_map():
    from deepcsrl.games import adversary_game

    grid = parse_map(GOOD.replace("{b}", "{a}"))
    with pytest.raises(GameError, match="reserves"):
        adversary_game(grid, (0, 0), (1, 0))


@pytest.mark.parametrize(
    "text, message",
    [
        (GOOD.replace("  .T.\n", "  .T..\n"), "line 4: row has 4 cells"),
        (GOOD.replace(".T.", ".X."), "line 4, column 4: unknown cell kind 'X'"),
        (GOOD.replace("{} {c,d} {}", "{} {c,d} {} {e}"), "line 7, column 15: label for column 3"),
        (GOOD.replace("{b} {} {}", "{b} c {}"), "line 6, column 7: label 'c' is not a set"),
        (GOOD + "  {} {} {}\n", "line 8: labels for row 2"),
        (GOOD.replace("{b}", "{b-x}"), "proposition 'b-x' is not a name"),
        ("name: x\nlabels: |\n  {}\n", "missing 'layout:'"),
        ("layout: [\n", "not valid YAML"),
    ],
)
def test_bad_maps_name_line_and_column(text, message):
    with pytest.raises(GameError, match=message):
        parse_map(text, source="bad.yaml")


def test_unknown_shipped_map_and_missing_file(tmp_path):
    with pytest.raises(GameError, match="shipped maps: \\['adversary', 'robust'\\]"):
        load_map("nonexistent")
    with pytest.raises(GameError, match="cannot read map file"):
        load_map(tmp_path / "missing.yaml")


def test_a_users_map_takes_either_dynamics_from_the_default_game_config(tmp_path):
    # README's "your own map" overrides, on top of the default game (robust's config): the
    # adversary's start must be an option there too, not a Hydra "not in struct" error
    from deepcsrl.configs import compose
    from deepcsrl.experiment import ConfigError, build_grid_game

    path = tmp_path / "tiny.yaml"
    path.write_text(GOOD)
    mine = [f"game.map={path}", "game.start=[1,0]"]
    robust = build_grid_game(compose(mine).game)
    assert robust.dynamics == "robust" and robust.game.start == robust.state((1, 0))
    adversary = build_grid_game(compose([*mine, "game.dynamics=adversary",
                                         "game.adversary_start=[0,1]"]).game)
    assert adversary.dynamics == "adversary"
    assert adversary.game.start == adversary.state((1, 0), (0, 1))
    with pytest.raises(ConfigError, match="game.dynamics=adversary needs game.adversary_start"):
        build_grid_game(compose([*mine, "game.dynamics=adversary"]).game)


@pytest.mark.parametrize("name, overrides, optimum", [
    ("patrol", ["game.dynamics=robust", "game.start=[4,4]", 'spec.formula="GF g & GF h & G !t"'],
     1.0),
    ("hide", ["+exp=adversary", "game.start=[0,1]", "game.adversary_start=[4,4]"], 0.2),
    ("detour", ["game.start=[2,0]", 'spec.formula="GF a & GF b & G !t"'], 1.0),
    ("rooms", ["game.start=[2,2]", 'spec.formula="(GF a & GF b) | (GF c & FG !a)"'], 1.0),
    ("chase", ["+exp=adversary", "game.start=[0,0]", "game.adversary_start=[3,2]",
               'spec.formula="!a U (g & (!a U h))"'], 0.0727091441)])
def test_the_example_maps_give_the_optima_the_readme_reports(name, overrides, optimum):
    from pathlib import Path

    from deepcsrl.configs import compose
    from deepcsrl.experiment import build_setup
    from deepcsrl.experiment import optimum as solve_optimum

    cfg = compose([*overrides, f"game.map={Path(__file__).parents[1] / 'examples' / name}.yaml",
                   "solve.cache_dir=null"])
    bounds = solve_optimum(cfg, build_setup(cfg))
    assert bounds.at(bounds.product.start) == pytest.approx((optimum, optimum), abs=1e-9)
