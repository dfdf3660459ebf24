"""Building floors for tests and the buildings table: ROS map_server occupancy grids (YAML + PGM,
0.05 m cells), each with its task in a `tsd:` section.

They hold what real floors have and the paper's maps lack: doorways of 0.8 m, a 90-degree turn
right after a door, corridors from 1.0 m, a spiral, a switchback, and a gap too narrow for the
box (which must be refused with an error naming it).

Run: python3 scripts/make_building_floors.py  (needs Pillow); writes maps/buildings/.
"""

import os

from PIL import Image, ImageDraw

RES = 0.05
OUT = os.path.join(os.path.dirname(__file__), "..", "maps", "buildings")


class Floor:
    """An all-occupied grid of w x h metres into which free space is carved."""

    def __init__(self, w_m, h_m):
        self.w, self.h = int(round(w_m / RES)), int(round(h_m / RES))
        self.im = Image.new("L", (self.w, self.h), 0)
        self.d = ImageDraw.Draw(self.im)

    def _px(self, x, y):
        return x / RES, self.h - y / RES

    def rect(self, x0, y0, x1, y1):
        """Carve the free rectangle [x0, x1] x [y0, y1] (metres)."""
        a, b = self._px(x0, y1), self._px(x1, y0)
        self.d.rectangle([round(a[0]), round(a[1]), round(b[0]) - 1, round(b[1]) - 1], fill=254)

    def corridor(self, pts, width):
        """Carve a corridor of `width` along the polyline `pts` (square ends and corners)."""
        hw = width / 2
        for (x0, y0), (x1, y1) in zip(pts, pts[1:], strict=False):
            self.rect(min(x0, x1) - hw, min(y0, y1) - hw, max(x0, x1) + hw, max(y0, y1) + hw)

    def save(self, name, description, start, goal):
        os.makedirs(OUT, exist_ok=True)
        self.im.save(os.path.join(OUT, f"{name}.pgm"))
        with open(os.path.join(OUT, f"{name}.yaml"), "w") as f:
            f.write(
                f"image: {name}.pgm\nresolution: {RES}\norigin: [0.0, 0.0, 0.0]\nnegate: 0\n"
                "occupied_thresh: 0.65\nfree_thresh: 0.196\n"
                f'tsd:\n  name: {name}\n  description: "{description}"\n'
                f"  task:\n    box_start: [{start[0]}, {start[1]}]\n"
                f"    goal: [{goal[0]}, {goal[1]}]\n"
            )


def door_turn():
    # A 4 x 4 m room; a 0.8 m door in its top wall (0.15 m) onto a 1.5 m corridor running
    # right: the box turns 90 degrees right after the door.
    f = Floor(12.0, 6.5)
    f.rect(0.15, 0.15, 4.15, 4.15)
    f.rect(0.15, 4.30, 11.85, 5.80)  # the corridor, 1.5 m
    f.rect(1.60, 4.10, 2.40, 4.35)  # the door, 0.8 m
    f.save(
        "door_turn",
        "a room, a 0.8 m door, a 1.5 m corridor turning right after it",
        (2.0, 1.5),
        (10.5, 5.05),
    )


def door080():
    f = Floor(9.45, 4.30)
    f.rect(0.15, 0.15, 4.15, 4.15)
    f.rect(4.30, 0.15, 9.30, 4.15)
    f.rect(4.10, 2.20, 4.35, 3.00)  # 0.8 m door, off the rooms' middle
    f.save(
        "door080",
        "two rooms joined by a 0.8 m doorway off their middle line",
        (1.5, 1.2),
        (7.5, 3.2),
    )


def corridor_1m():
    f = Floor(10.0, 8.0)
    f.corridor([(1.0, 1.0), (8.5, 1.0), (8.5, 6.5)], 1.0)
    f.save("corridor_1m", "an L corridor 1.0 m wide", (1.0, 1.0), (8.5, 6.2))


def spiral():
    f = Floor(11.0, 11.0)
    w = 1.2
    pts = [
        (1.0, 1.0),
        (10.0, 1.0),
        (10.0, 10.0),
        (1.0, 10.0),
        (1.0, 3.4),
        (7.6, 3.4),
        (7.6, 7.6),
        (3.4, 7.6),
        (3.4, 5.6),
    ]
    f.corridor(pts, w)
    f.save("spiral", "a square spiral corridor 1.2 m wide", (1.0, 1.0), (3.4, 5.8))


def switchback():
    f = Floor(10.0, 9.0)
    w = 1.2
    pts = [
        (1.0, 1.0),
        (9.0, 1.0),
        (9.0, 3.0),
        (1.0, 3.0),
        (1.0, 5.0),
        (9.0, 5.0),
        (9.0, 7.0),
        (1.0, 7.0),
    ]
    f.corridor(pts, w)
    f.save(
        "switchback",
        "a switchback of 1.2 m corridors with four 180-degree turns",
        (1.0, 1.0),
        (1.3, 7.0),
    )


def pillar_lane():
    # A 10.5 m hall with three rows of six 0.4 m square pillars (a 1.3 m pitch along the rows,
    # 0.8 m apart across them) and walls 0.3 m outside the outer rows, so the only way through
    # is one of the two 0.8 m lanes between the rows, with 0.9 m gaps between the pillars on
    # both sides (the TurtleBot3 world's layout, longer). Made after the lane layout of the
    # SLE's building regime, as a floor of that class it was not trained on.
    f = Floor(10.5, 5.6)
    f.rect(0.15, 1.1, 10.35, 4.5)
    half = 0.2
    for i in range(6):
        x = 1.9 + 1.3 * i
        for y in (1.6, 2.8, 4.0):
            a, b = f._px(x - half, y + half), f._px(x + half, y - half)
            f.d.rectangle([round(a[0]), round(a[1]), round(b[0]) - 1, round(b[1]) - 1], fill=0)
    f.save(
        "pillar_lane",
        "a hall with three rows of pillars; the box goes along a 0.8 m lane",
        (0.8, 2.35),
        (9.6, 2.1),
    )


def too_narrow():
    f = Floor(9.45, 4.30)
    f.rect(0.15, 0.15, 4.15, 4.15)
    f.rect(4.30, 0.15, 9.30, 4.15)
    f.rect(4.10, 1.90, 4.35, 2.35)  # a 0.45 m gap: the box cannot pass
    f.save(
        "too_narrow", "two rooms joined by a 0.45 m gap the box cannot pass", (2.0, 2.0), (7.0, 2.0)
    )


if __name__ == "__main__":
    for make in (door_turn, door080, corridor_1m, spiral, switchback, pillar_lane, too_narrow):
        make()
    print("wrote", sorted(os.listdir(OUT)))
