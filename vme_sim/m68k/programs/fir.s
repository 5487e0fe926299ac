| FIR's inner loops in 68000 machine code (Motorola syntax; GNU as, -m68000).
|
| The Framestore-7 keeps a frame as 512 memory lines of 384 bytes. Field row r of a
| field of parity p is memory line 2r + p, so a field is addressed from
| A1 = memory base + 384 * p, and field row r starts at A1 + 768 * r.
| Every routine returns with RTS; its arguments and results are in registers
| (the host's driver sets them, see vme_sim/m68k/programs.py).

        .text

| probe: scan matrix points, computing each address from its (row, col).
|   in:  D0.w reference row, D1.w reference col (field lines, pixels)
|        A0 -> points, two words each: row offset, col offset
|        D2.w number of points - 1 (at least one point)
|        A1 field base
|   out: Z clear if a white point was found; D2.w = points left after it
|        (its index is n - 1 - D2); Z set and D2.w = -1 if none.
        .globl  probe
probe:
probe_next:
        move.w  (%a0)+,%d3              | row offset
        add.w   %d0,%d3                 | row
        mulu.w  #768,%d3                | byte offset of the field row
        move.w  (%a0)+,%d4              | col offset
        add.w   %d1,%d4                 | col
        ext.l   %d4
        add.l   %d4,%d3
        tst.b   0(%a1,%d3.l)            | read the pixel: the Framestore-7 access
        dbne    %d2,probe_next          | next point, unless white
        rts

| probe_table: the same scan with every point's byte offset computed in advance.
|   in:  A0 -> points, one long each: byte offset from the reference pixel
|        A2 reference pixel's address, D2.w number of points - 1
|   out: as probe.
        .globl  probe_table
probe_table:
table_next:
        move.l  (%a0)+,%d3
        tst.b   0(%a2,%d3.l)
        dbne    %d2,table_next
        rts

| run: count white pixels stepping from A2 by D5 bytes, reading at most D6.w of them.
|   in:  A2 start pixel (not read), D5.l step (+-1: a line, +-768: a column), D6.w limit
|   out: D7.w white pixels counted (0..limit); A2 unchanged.
        .globl  run
run:
run_chord:
        moveq   #0,%d7
        movea.l %a2,%a3
run_next:
        cmp.w   %d6,%d7
        bge.s   run_done
        adda.l  %d5,%a3
        tst.b   (%a3)                   | read one pixel of the chord
        beq.s   run_done
        addq.w  #1,%d7
        bra.s   run_next
run_done:
        rts

| centre: the chords of Fig. 3 from a white point P.
|   in:  D0.w row and D1.w col of P, A1 field base,
|        D3.w longest run left/right, D4.w longest run up/down,
|        A4 -> 8 words for the results
|   out: (A4) left, right, up, down, left2, right2 (pixels counted beyond each
|        chord's start), mc (column of the vertical chord), mr (row of the last
|        horizontal chord). The centre is (row + (down - up) / 2, mc + (right2 - left2) / 2).
        .globl  centre
centre:
centre_chords:
        moveq   #0,%d2
        move.w  %d0,%d2
        mulu.w  #768,%d2
        moveq   #0,%d6
        move.w  %d1,%d6
        add.l   %d6,%d2
        lea     0(%a1,%d2.l),%a2        | P
        move.w  %d3,%d6
        moveq   #-1,%d5
        bsr.w   run_chord               | h1: to the left
        move.w  %d7,(%a4)
        moveq   #1,%d5
        bsr.w   run_chord               | h2: to the right
        move.w  %d7,2(%a4)
        move.w  %d7,%d2
        sub.w   (%a4),%d2
        asr.w   #1,%d2                  | (right - left) >> 1
        ext.l   %d2
        adda.l  %d2,%a2                 | the vertical chord's column
        add.w   %d1,%d2
        move.w  %d2,12(%a4)             | mc
        move.w  %d4,%d6
        move.l  #-768,%d5
        bsr.w   run_chord               | v1: up
        move.w  %d7,4(%a4)
        move.l  #768,%d5
        bsr.w   run_chord               | v2: down
        move.w  %d7,6(%a4)
        move.w  %d7,%d2
        sub.w   4(%a4),%d2
        asr.w   #1,%d2                  | (down - up) >> 1
        move.w  %d2,%d5
        add.w   %d0,%d5
        move.w  %d5,14(%a4)             | mr
        muls.w  #768,%d2
        adda.l  %d2,%a2                 | M
        move.w  %d3,%d6
        moveq   #-1,%d5
        bsr.w   run_chord               | left again, at M's row
        move.w  %d7,8(%a4)
        moveq   #1,%d5
        bsr.w   run_chord               | right again
        move.w  %d7,10(%a4)
        rts

| exclusion: is a white point inside one of the exclusion areas (3.5)?
|   in:  D0.w 2 * row, D1.w 2 * col of the point (half lines, half pixels)
|        A0 -> areas, 16 bytes each: 2*row.w, 2*col.w, a.w, b.w, a*a.w, b*b.w,
|        (a*b)^2.l, where a and b are the ellipse's half-axes in half lines and
|        half pixels (at most 255); D7.w number of areas - 1
|   out: D2.l = 1 if inside one (A0 at it), 0 if inside none.
        .globl  exclusion
exclusion:
excl_area:
        move.w  %d0,%d2
        sub.w   (%a0),%d2
        bpl.s   excl_dr
        neg.w   %d2
excl_dr:
        cmp.w   4(%a0),%d2              | |dr| > a: outside the box
        bgt.s   excl_next
        move.w  %d1,%d3
        sub.w   2(%a0),%d3
        bpl.s   excl_dc
        neg.w   %d3
excl_dc:
        cmp.w   6(%a0),%d3              | |dc| > b: outside the box
        bgt.s   excl_next
        mulu.w  %d2,%d2
        mulu.w  10(%a0),%d2             | dr^2 b^2
        mulu.w  %d3,%d3
        mulu.w  8(%a0),%d3              | dc^2 a^2
        add.l   %d3,%d2
        cmp.l   12(%a0),%d2
        bls.s   excl_in
excl_next:
        lea     16(%a0),%a0
        dbra    %d7,excl_area
        moveq   #0,%d2
        rts
excl_in:
        moveq   #1,%d2
        rts

| raster: the systematic scan's inner loop, one lattice row of points.
|   in:  A0 first point's address, D1.w step in bytes, D2.w points - 1
|   out: Z clear at the first white point (A0 at it); Z set if none.
        .globl  raster
raster:
raster_next:
        tst.b   (%a0)
        bne.s   raster_done
        adda.w  %d1,%a0
        dbra    %d2,raster_next
raster_done:
        rts
