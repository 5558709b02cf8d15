import numpy as np
from helpers import random_walks
from PIL import Image

from search.instance import random_instance
from search.plotting import animate_solution, plot_instance, plot_solution


def test_pictures_and_animation(tmp_path):
    inst = random_instance("box", 3, 0, num_vertices=200)
    plot_instance(inst, str(tmp_path / "i.png"))
    paths = random_walks(inst, np.random.default_rng(0), 5)
    plot_solution(inst, paths, str(tmp_path / "s.png"))
    animate_solution(inst, paths, str(tmp_path / "a.gif"), substeps=2)
    for name in ("i.png", "s.png"):
        with Image.open(tmp_path / name) as im:
            assert im.size[0] > 300 and im.format == "PNG"
    with Image.open(tmp_path / "a.gif") as im:
        assert im.format == "GIF" and im.n_frames == 2 * (max(len(p) for p in paths) - 1) + 1
