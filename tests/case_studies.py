"""The paper's two case studies as (game, formula), shared by the tests."""

from deepcsrl.games import adversary_game, load_map, robust_game

PHI1 = "GF b & GF c & (FG d | FG e)"
PHI2 = f"({PHI1}) & G !a"


def case_study(case: str):
    """``(game, formula)`` of ``robust`` (φ1) or ``adversary`` (φ2)."""
    if case == "robust":
        return robust_game(load_map("robust")).game, PHI1
    return adversary_game(load_map("adversary")).game, PHI2


def case_study_product(case: str, discounts=None):
    """The product game of :func:`case_study` ``case`` at ``discounts`` (a
    :class:`~deepcsrl.product.Discounts`; default: the paper's)."""
    from deepcsrl.logic import translate
    from deepcsrl.product import build_product

    game, formula = case_study(case)
    return build_product(game, translate(formula), discounts)
