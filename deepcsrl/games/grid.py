"""Grid worlds: text maps, and the two dynamics of the paper's case studies.

A map (YAML, see ``maps/robust.yaml``) has a ``layout`` block, one character per cell (``.`` empty,
``#`` obstacle, ``T`` absorbing), and a ``labels`` block with one proposition set per cell
(``{b,d}``, ``{}``). Rows go top to bottom, columns left to right; a cell is ``(row, column)``.

Dynamics:

* :func:`robust_game` (paper V-A): the controller picks N/S/E/W; the game then is in an environment
  state (cell, direction) labeled like the cell, where the environment picks how the move is
  perturbed: None (intended move w.p. 1), Both (0.8 intended, 0.1 each side), Right / Left (0.9
  intended, 0.1 to the right / left of the intended direction).
* :func:`adversary_game` (paper V-B): two agents; each move goes in the intended direction w.p. 0.8
  and to each perpendicular side w.p. 0.1. The controller moves the robot, then the environment
  moves the adversary. The label is the robot cell's, plus ``a`` when both share a cell.

Moves into an obstacle or off the grid leave the agent in place; an agent in an absorbing cell
stays.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from functools import cached_property
from importlib import resources
from pathlib import Path

import numpy as np
import yaml

from deepcsrl.games.game import CONTROLLER, ENVIRONMENT, GameError, StochasticGame

EMPTY, OBSTACLE, ABSORBING = ".", "#", "T"
CELL_KINDS = {EMPTY: "empty", OBSTACLE: "obstacle", ABSORBING: "absorbing"}

DIRECTIONS = ("N", "S", "E", "W")
STEP = {"N": (-1, 0), "S": (1, 0), "E": (0, 1), "W": (0, -1)}
RIGHT_OF = {"N": "E", "E": "S", "S": "W", "W": "N"}
LEFT_OF = {v: k for k, v in RIGHT_OF.items()}
PERTURBATIONS = ("None", "Both", "Right", "Left")
CAUGHT = "a"
"""Proposition that holds in the adversary game when robot and adversary share a cell."""

_LABEL_TOKEN = re.compile(r"\{([^{}]*)\}")


@dataclass(frozen=True, eq=False)
class GridMap:
    """A rectangular grid: ``kinds[r][c]`` in ``. # T``, ``labels[r][c]`` a set of propositions."""

    name: str
    kinds: tuple[str, ...]
    labels: tuple[tuple[frozenset[str], ...], ...]

    @property
    def rows(self) -> int:
        return len(self.kinds)

    @property
    def cols(self) -> int:
        return len(self.kinds[0])

    @property
    def aps(self) -> tuple[str, ...]:
        return tuple(sorted(set().union(*(cell for row in self.labels for cell in row))))

    def free_cells(self) -> list[tuple[int, int]]:
        """Cells an agent can occupy (not obstacles), row by row."""
        return [(r, c) for r in range(self.rows) for c in range(self.cols)
                if self.kinds[r][c] != OBSTACLE]

    def move(self, cell: tuple[int, int], direction: str) -> tuple[int, int]:
        """Where an agent in ``cell`` ends up when it moves in ``direction`` unperturbed."""
        r, c = cell
        if self.kinds[r][c] == ABSORBING:
            return cell
        dr, dc = STEP[direction]
        nr, nc = r + dr, c + dc
        if not (0 <= nr < self.rows and 0 <= nc < self.cols) or self.kinds[nr][nc] == OBSTACLE:
            return cell
        return nr, nc

    def check_cell(self, cell, what: str) -> tuple[int, int]:
        r, c = (int(v) for v in cell)
        if not (0 <= r < self.rows and 0 <= c < self.cols):
            raise GameError(f"{what} {cell} is outside the {self.rows}x{self.cols} map {self.name}")
        if self.kinds[r][c] == OBSTACLE:
            raise GameError(f"{what} {cell} is an obstacle on map {self.name}")
        return r, c


@dataclass(frozen=True, eq=False)
class GridGame:
    """A game built from a grid map, with the cell of each agent in each state.

    Attributes:
        robot_cell: ``int64 [S, 2]`` (row, column) of the robot.
        adversary_cell: ``int64 [S, 2]``, or ``-1`` where the game has no adversary.
    """

    game: StochasticGame
    map: GridMap
    dynamics: str
    robot_cell: np.ndarray
    adversary_cell: np.ndarray

    @cached_property
    def _controller_states(self) -> dict[tuple[int, int, int, int], int]:
        """(robot row, column, adversary row, column) -> controller state; the adversary's are
        ``-1`` where the game has none. Built once: :meth:`state` is called per grid cell, and
        a scan of every state per call took 7 ms each at N = 20 (18 s of ``solve.py``)."""
        controller = np.flatnonzero(self.game.owner == CONTROLLER)
        cells = np.concatenate([self.robot_cell[controller], self.adversary_cell[controller]], 1)
        lookup: dict[tuple[int, int, int, int], int] = {}
        for key, s in zip(map(tuple, cells.tolist()), controller.tolist()):
            lookup.setdefault(key, s)  # the lowest state with those cells, as a scan returns
        return lookup

    def state(self, robot, adversary=None) -> int:
        """The controller state with the robot (and the adversary) in the given cells."""
        robot = self.map.check_cell(robot, "robot cell")
        if self.dynamics == "adversary":
            if adversary is None:
                raise GameError("the adversary game needs the adversary's cell too")
            adversary = self.map.check_cell(adversary, "adversary cell")
        else:
            adversary = (-1, -1)
        try:
            return self._controller_states[(*robot, *adversary)]
        except KeyError:
            raise GameError(f"no controller state has the robot at {robot}"
                            + (f" and the adversary at {adversary}"
                               if self.dynamics == "adversary" else "")) from None


# ---------------------------------------------------------------------------------------------
# maps


def load_map(name_or_path: str | Path) -> GridMap:
    """A shipped map by name (``robust``, ``adversary``) or a map file by path."""
    path = Path(name_or_path)
    if not path.suffix:
        shipped = resources.files("deepcsrl.games") / "maps" / f"{name_or_path}.yaml"
        if not shipped.is_file():
            names = sorted(p.name.removesuffix(".yaml")
                           for p in (resources.files("deepcsrl.games") / "maps").iterdir())
            raise GameError(f"no shipped map {name_or_path!r}; shipped maps: {names}")
        return parse_map(shipped.read_text(), source=f"{name_or_path}.yaml")
    try:
        text = path.read_text()
    except OSError as error:
        raise GameError(f"cannot read map file {str(path)!r}: {error.strerror}") from None
    return parse_map(text, source=str(path))


def parse_map(text: str, source: str = "<map>") -> GridMap:
    """Parse a map; errors name the file, line and column.

    Raises:
        GameError: YAML errors, missing blocks, ragged rows, unknown cell kinds, malformed label
            sets, or labels for cells that do not exist.
    """
    try:
        root = yaml.compose(text)
    except yaml.YAMLError as error:
        raise GameError(f"{source}: not valid YAML: {error}") from None
    if root is None or not isinstance(root, yaml.MappingNode):
        raise GameError(f"{source}: a map needs the keys 'layout' and 'labels'")
    nodes = {key.value: value for key, value in root.value}
    for key in ("layout", "labels"):
        if key not in nodes or not isinstance(nodes[key], yaml.ScalarNode):
            raise GameError(f"{source}: missing '{key}:' block (one row per line)")
    raw_lines = text.splitlines()
    name = nodes["name"].value if "name" in nodes else Path(source).stem

    layout = _block_rows(nodes["layout"], raw_lines)
    if not layout:
        raise GameError(f"{source}: 'layout' has no rows")
    width = len(layout[0][2])
    kinds = []
    for line_no, column0, row in layout:
        if len(row) != width:
            raise GameError(f"{source}, line {line_no}: row has {len(row)} cells, the first row "
                            f"has {width} (rows must all be equally long)")
        for c, char in enumerate(row):
            if char not in CELL_KINDS:
                raise GameError(f"{source}, line {line_no}, column {column0 + c}: unknown cell "
                                f"kind {char!r} (use . empty, # obstacle, T absorbing)")
        kinds.append(row)

    label_rows = _block_rows(nodes["labels"], raw_lines)
    if len(label_rows) > len(kinds):
        line_no = label_rows[len(kinds)][0]
        raise GameError(f"{source}, line {line_no}: labels for row {len(kinds)}, but the layout "
                        f"has only {len(kinds)} rows")
    labels = []
    for line_no, column0, row in label_rows:
        cells = []
        for match in re.finditer(r"\{[^{}]*\}|\S+", row):  # a set may hold spaces: {a, b}
            token = match.group()
            column = column0 + match.start()
            parsed = _LABEL_TOKEN.fullmatch(token)
            if parsed is None:
                raise GameError(f"{source}, line {line_no}, column {column}: label {token!r} is "
                                "not a set like {b,d} or {}")
            if len(cells) == width:
                raise GameError(f"{source}, line {line_no}, column {column}: label for column "
                                f"{len(cells)}, but the layout has only {width} columns")
            props = [p.strip() for p in parsed.group(1).split(",") if p.strip()]
            for prop in props:
                if not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", prop):
                    raise GameError(f"{source}, line {line_no}, column {column}: proposition "
                                    f"{prop!r} is not a name")
            cells.append(frozenset(props))
        if len(cells) != width:
            raise GameError(f"{source}, line {line_no}: {len(cells)} label sets, the layout has "
                            f"{width} columns")
        labels.append(tuple(cells))
    while len(labels) < len(kinds):  # rows without labels are unlabeled
        labels.append(tuple(frozenset() for _ in range(width)))
    return GridMap(name, tuple(kinds), tuple(labels))


def _block_rows(node: yaml.ScalarNode, raw_lines: list[str]) -> list[tuple[int, int, str]]:
    """Non-empty rows of a YAML block scalar as (1-based line, 1-based column, text)."""
    # A literal block ('|') starts on the line after its indicator.
    first = node.start_mark.line + (1 if node.style in ("|", ">") else 0)
    rows = []
    for offset, row in enumerate(node.value.splitlines()):
        if not row.strip():
            continue
        line_index = first + offset
        raw = raw_lines[line_index] if line_index < len(raw_lines) else row
        column0 = raw.find(row.strip()) + 1 if row.strip() in raw else 1
        rows.append((line_index + 1, column0, row.strip()))
    return rows


def adversary_family_map(size: int) -> GridMap:
    """An adversary-style ``size × size`` map; ``size = 5`` is the paper's map.

    Row 0 has two safe zones (``d``) in its corners, with obstacles between them. Two vertical
    corridors (columns 1 and ``size-2``) lead down from row 1 to row ``c = max(2, size // 3)``;
    on odd rows they run between absorbing traps, elsewhere between obstacles. Below them is an
    open area with two safe zones (``e``) in its corners. ``b`` and ``c`` mark one cell of each
    zone, so the robot can visit both without leaving a zone.
    """
    if size < 5:
        raise GameError(f"adversary maps need size >= 5, got {size}")
    n, last = size, size - 1
    corridor_end = max(2, n // 3)
    kinds = [[EMPTY] * n for _ in range(n)]
    labels = [[set() for _ in range(n)] for _ in range(n)]
    for c in range(2, n - 2):
        kinds[0][c] = OBSTACLE
    for r in range(1, corridor_end + 1):
        for c in range(n):
            if c in (1, n - 2):
                continue
            beside = c in (0, 2, n - 3, last)
            kinds[r][c] = ABSORBING if (r % 2 == 1 and beside) else OBSTACLE
    top = {(0, 0): "bd", (0, 1): "cd", (0, n - 2): "cd", (0, last): "bd"}
    bottom = {(corridor_end + 1, 0): "ce", (corridor_end + 1, last): "ce",
              (last, 0): "be", (last, last): "be"}
    for (r, c), props in {**top, **bottom}.items():
        labels[r][c] = set(props)
    return GridMap(f"adversary{n}", tuple("".join(row) for row in kinds),
                   tuple(tuple(frozenset(cell) for cell in row) for row in labels))


# ---------------------------------------------------------------------------------------------
# dynamics


def _distribution(grid: GridMap, cell, weights: dict[str, float]) -> dict[tuple[int, int], float]:
    """Successor cells of moving in each direction with the given weights (merged by cell)."""
    result: dict[tuple[int, int], float] = {}
    for direction, weight in weights.items():
        target = grid.move(cell, direction)
        result[target] = result.get(target, 0.0) + weight
    return result


def _pad(distributions: list[list[dict]], num_states: int, num_actions: int, index):
    """Padded successor/probability arrays from per-state, per-action distributions."""
    K = max(len(d) for row in distributions for d in row if d is not None)
    successors = np.zeros((num_states, num_actions, K), dtype=np.int64)
    probabilities = np.zeros((num_states, num_actions, K))
    mask = np.zeros((num_states, num_actions), dtype=bool)
    for s, row in enumerate(distributions):
        for a, distribution in enumerate(row):
            if distribution is None:
                continue
            mask[s, a] = True
            for j, (target, p) in enumerate(distribution.items()):
                successors[s, a, j], probabilities[s, a, j] = index(target), p
    return mask, successors, probabilities


def robust_game(grid: GridMap, start=(0, 0)) -> GridGame:
    """The robust-control game on ``grid`` (paper V-A), the robot starting at ``start``.

    States: one controller state per free cell, then one environment state per (free cell,
    intended direction). Controller actions N/S/E/W, environment actions None/Both/Right/Left.
    """
    start = grid.check_cell(start, "start cell")
    cells = grid.free_cells()
    cell_index = {cell: i for i, cell in enumerate(cells)}
    F = len(cells)
    S = F * (1 + len(DIRECTIONS))

    def env_state(cell, direction):
        return F + cell_index[cell] * len(DIRECTIONS) + DIRECTIONS.index(direction)

    distributions: list[list] = []
    owner = np.zeros(S, dtype=np.int8)
    robot = np.zeros((S, 2), dtype=np.int64)
    names = []
    for cell in cells:  # controller states: the choice goes to (cell, direction) for sure
        distributions.append([{("env", cell, d): 1.0} for d in DIRECTIONS])
        robot[len(names)] = cell
        names.append(f"robot {cell}")
    for cell in cells:
        for d in DIRECTIONS:
            s = len(names)
            owner[s] = ENVIRONMENT
            robot[s] = cell
            names.append(f"robot {cell} moving {d}")
            right, left = RIGHT_OF[d], LEFT_OF[d]
            distributions.append([
                _distribution(grid, cell, {d: 1.0}),
                _distribution(grid, cell, {d: 0.8, right: 0.1, left: 0.1}),
                _distribution(grid, cell, {d: 0.9, right: 0.1}),
                _distribution(grid, cell, {d: 0.9, left: 0.1}),
            ])

    def index(target):
        if target[0] == "env":
            return env_state(target[1], target[2])
        return cell_index[target]

    mask, successors, probabilities = _pad(distributions, S, len(DIRECTIONS), index)
    aps = grid.aps
    labels = np.array([_label_mask(grid.labels[r][c], aps) for r, c in robot], dtype=np.int64)
    game = StochasticGame(aps, owner, mask, successors, probabilities, labels,
                          start=cell_index[start], action_names=DIRECTIONS,
                          environment_action_names=PERTURBATIONS, state_names=names)
    return GridGame(game, grid, "robust", robot, np.full((S, 2), -1, dtype=np.int64))


def adversary_game(grid: GridMap, robot_start=(0, 3), adversary_start=(4, 1)) -> GridGame:
    """The avoiding-adversary game on ``grid`` (paper V-B).

    States: ``(robot cell, adversary cell, turn)`` for all free cells, index
    ``(robot * F + adversary) * 2 + turn`` with turn 0 the controller's. Both players' actions are
    N/S/E/W with 0.8 intended and 0.1 to each side.
    """
    if CAUGHT in grid.aps:
        raise GameError(f"map {grid.name} labels cells with {CAUGHT!r}, which the adversary game "
                        f"reserves for 'robot and adversary share a cell': rename it")
    robot_start = grid.check_cell(robot_start, "robot start cell")
    adversary_start = grid.check_cell(adversary_start, "adversary start cell")
    cells = grid.free_cells()
    cell_index = {cell: i for i, cell in enumerate(cells)}
    F = len(cells)
    S = F * F * 2
    slip = {d: {d: 0.8, RIGHT_OF[d]: 0.1, LEFT_OF[d]: 0.1} for d in DIRECTIONS}
    # successor distributions of one agent per cell and direction, shared by both agents
    moves = [[_distribution(grid, cell, slip[d]) for d in DIRECTIONS] for cell in cells]

    K = max(len(d) for row in moves for d in row)
    successors = np.zeros((S, len(DIRECTIONS), K), dtype=np.int64)
    probabilities = np.zeros((S, len(DIRECTIONS), K))
    for f in range(F):
        for a in range(len(DIRECTIONS)):
            for j, (target, p) in enumerate(moves[f][a].items()):
                t = cell_index[target]
                # robot in f moves (turn 0 -> 1): states (f, x, 0) for every x
                x = np.arange(F)
                successors[(f * F + x) * 2, a, j] = (t * F + x) * 2 + 1
                probabilities[(f * F + x) * 2, a, j] = p
                # adversary in f moves (turn 1 -> 0): states (r, f, 1) for every r
                r = np.arange(F)
                successors[(r * F + f) * 2 + 1, a, j] = (r * F + t) * 2
                probabilities[(r * F + f) * 2 + 1, a, j] = p
    state = np.arange(S)
    robot_f, adversary_f, turn = state // 2 // F, state // 2 % F, state % 2
    cell_array = np.array(cells, dtype=np.int64)
    aps = tuple(sorted(set(grid.aps) | {CAUGHT}))
    cell_labels = np.array([_label_mask(grid.labels[r][c], aps) for r, c in cells], np.int64)
    labels = cell_labels[robot_f] | np.where(robot_f == adversary_f, 1 << aps.index(CAUGHT), 0)
    game = StochasticGame(
        aps, turn.astype(np.int8), np.ones((S, len(DIRECTIONS)), dtype=bool), successors,
        probabilities, labels,
        start=(cell_index[robot_start] * F + cell_index[adversary_start]) * 2,
        action_names=DIRECTIONS,
        state_names=[f"robot {cells[r]} adversary {cells[x]} {'controller' if t == 0 else 'env'}"
                     for r, x, t in zip(robot_f, adversary_f, turn)],
    )
    return GridGame(game, grid, "adversary", cell_array[robot_f], cell_array[adversary_f])


def _label_mask(props, aps) -> int:
    return sum(1 << aps.index(p) for p in props)
