"""A banquet hall with hundreds of table and chair legs, as a ROS map_server occupancy grid.

`many_legs.yaml` + `many_legs.pgm` (0.05 m cells): a 16 x 14.5 m hall, 0.15 m walls, 20 tables
of 1.2 x 0.8 m in 4 rows of 5, each with four 5 cm legs and four chairs (0.45 m square, four
4 cm legs each) along its long sides: 400 legs of one or two cells, 1.4 m aisles between the
groups. The task crosses the hall corner to corner through the aisles. It is the floor on
which the planner's and the simulator's cost with hundreds of small obstacles is measured.
Pure Python (no Pillow needed): python3 make_many_legs.py writes the two files beside it."""

RES = 0.05
W_M, H_M = 16.0, 14.5
W, H = int(round(W_M / RES)), int(round(H_M / RES))


def main():
    img = bytearray([0] * (W * H))  # all occupied, then carve the hall

    def fill(x0, y0, x1, y1, v):  # metres, map frame (origin 0,0); row 0 is the top (max y)
        c0, c1 = int(round(x0 / RES)), max(int(round(x0 / RES)) + 1, int(round(x1 / RES)))
        r0, r1 = int(round(y0 / RES)), max(int(round(y0 / RES)) + 1, int(round(y1 / RES)))
        for r in range(r0, r1):
            row = H - 1 - r
            for c in range(c0, c1):
                img[row * W + c] = v

    fill(0.15, 0.15, W_M - 0.15, H_M - 0.15, 254)
    legs = 0
    tw, th, pitch_x, pitch_y = 1.2, 0.8, 2.6, 3.3
    for i in range(5):
        for j in range(4):
            tx = 1.75 + i * pitch_x
            ty = 1.95 + j * pitch_y
            for lx in (tx, tx + tw - 0.05):  # table legs, 5 cm
                for ly in (ty, ty + th - 0.05):
                    fill(lx, ly, lx + 0.05, ly + 0.05, 0)
                    legs += 1
            for cx in (tx + 0.1, tx + 0.65):  # two chairs per long side, 4 cm legs
                for cy in (ty - 0.55, ty + th + 0.1):
                    for lx in (cx, cx + 0.41):
                        for ly in (cy, cy + 0.41):
                            fill(lx, ly, lx + 0.04, ly + 0.04, 0)
                            legs += 1
    with open("many_legs.pgm", "wb") as f:
        f.write(f"P5\n{W} {H}\n255\n".encode() + bytes(img))
    with open("many_legs.yaml", "w") as f:
        f.write(
            "image: many_legs.pgm\nresolution: 0.05\norigin: [0.0, 0.0, 0.0]\nnegate: 0\n"
            "occupied_thresh: 0.65\nfree_thresh: 0.196\n"
            "tsd:\n  name: many_legs\n"
            f'  description: "a banquet hall, 20 tables with 80 chairs: {legs} legs of 4-5 cm"\n'
            "  task:\n    box_start: [0.9, 0.9]\n    goal: [15.1, 13.6]\n"
        )
    print(f"{legs} legs")


if __name__ == "__main__":
    main()
