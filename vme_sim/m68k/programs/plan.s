| The plan interpreter: FIR's whole field as 68000 code (Motorola syntax; GNU as, -m68000).
|
| Assembled after fir.s, whose routines probe_table and centre it calls (by their local
| labels table_next and centre_chords: a branch to a global name would need a linker).  The field
| interrupt (autovectored, level 2) enters field_irq at the start of every field; the
| handler analyses the field the Framestore-7 has just stored, walking the plan's chain
| of matrices from the table the host's Python compiled into RAM at TABLE, and writes
| the centres it finds and its counts beside the table; RTE returns to the idle loop.
| The table's layout (offsets from TABLE; words and longs big-endian) is documented in
| vme_sim/m68k/interp.py and docs/hardware.md, section 8.

        .equ    TABLE, 0x010000
        .equ    DM_STATUS, 0x300102     | Digimax-7 status: bit 1 the memory being written
        .equ    DM_FIELD, 0x300104      | Digimax-7 field counter: the field being written
        .equ    FS0, 0x200000           | Framestore-7 memory 0 (memory 1 is 0x40000 on)

        .equ    H_NMAT, 0               | header: matrices in the chain (w)
        .equ    H_LIMC, 2               | longest horizontal chord run, pixels (w)
        .equ    H_LIMR, 4               | longest vertical chord run, field lines (w)
        .equ    H_NSLOT, 6              | marker slots (w)
        .equ    H_MATS, 8               | address of the first matrix record (l)
        .equ    H_MRES, 12              | address of the first matrix result (l)
        .equ    G_FIELD, 16             | results: the field analysed (w)
        .equ    G_CUR, 18               | the matrix being run (w)
        .equ    G_PROBES, 20            | matrix points read (l)
        .equ    G_PIXELS, 24            | chord pixels read (l)
        .equ    G_CENTRES, 28           | centres found (l)
        .equ    G_EXCL, 32              | exclusion areas tested (l)
        .equ    G_BASE, 36              | the field's base address (l)
        .equ    W_START, 40             | work: next point of the matrix (w)
        .equ    W_FOUND, 42             | markers found in the matrix (w)
        .equ    W_NAREA, 44             | exclusion areas in force (w)
        .equ    W_REFR, 46              | reference row (w)
        .equ    W_REFC, 48              | reference col (w)
        .equ    W_RADDR, 50             | reference pixel's address (l)
        .equ    W_CBUF, 56              | the centre routine's eight result words
        .equ    W_AREAS, 72             | the areas: 2 * row.w, 2 * col.w each (64 at most)
        .equ    SLOTS, 384              | marker slots: found.w, 2 * row.w, 2 * col.w, pad.w

        .equ    M_ANCHOR, 0             | matrix record: anchor's slot, or -1: fixed (w)
        .equ    M_QR, 2                 | fixed: reference row; else floor(2 * offset + 1) (w)
        .equ    M_QC, 4                 | the same for the column (w)
        .equ    M_N, 6                  | points (w)
        .equ    M_OFFS, 8               | -> points as byte offsets from the reference (l each)
        .equ    M_RC, 12                | -> points as (row, col) offsets (w, w each)
        .equ    M_WANT, 16              | markers to find (w)
        .equ    M_SLOT, 18              | slot of its first marker (w)
        .equ    M_HELPER, 20            | 1: a helper, its first white point anchors (w)
        .equ    M_EXR, 22               | largest |2 * drow| inside an area (w)
        .equ    M_EXW, 24               | -> largest |2 * dcol| inside, by |2 * drow| (w each)
        .equ    M_NEXCL, 28             | earlier markers whose areas apply (w)
        .equ    M_EXCL, 30              | -> their slots (w each) (l)
        .equ    M_SIZE, 40

        .equ    MR_STATUS, 0            | matrix result: 0 not run, 1 run, 2 anchor missing
        .equ    MR_FOUND, 2             | markers found (w)
        .equ    MR_PROBES, 4            | G_PROBES when it ended (l)
        .equ    MR_PIXELS, 8            | G_PIXELS when it ended (l)
        .equ    MR_SEG, 12              | points read when each marker was found (w each, 8)

        .text

| field_irq: the field interrupt's handler; analyses the field just stored, then RTE.
        .globl  field_irq
field_irq:
        movem.l %d0-%d7/%a0-%a6,-(%sp)
        lea     TABLE,%a5
        move.w  DM_FIELD,%d0            | the field being written now
        subq.w  #1,%d0                  | the field just stored
        move.w  %d0,G_FIELD(%a5)
        movea.l #FS0,%a1
        move.w  DM_STATUS,%d1
        btst    #1,%d1                  | memory 1 being written: the field is in memory 0
        bne.s   fi_parity
        adda.l  #0x40000,%a1
fi_parity:
        btst    #0,%d0                  | an odd field is on the odd memory lines
        beq.s   fi_even
        lea     384(%a1),%a1
fi_even:
        move.l  %a1,G_BASE(%a5)
        moveq   #0,%d0
        move.l  %d0,G_PROBES(%a5)
        move.l  %d0,G_PIXELS(%a5)
        move.l  %d0,G_CENTRES(%a5)
        move.l  %d0,G_EXCL(%a5)
        move.w  %d0,G_CUR(%a5)
        lea     SLOTS(%a5),%a0          | no marker found yet
        move.w  H_NSLOT(%a5),%d1
        bra.s   fi_slot_next
fi_slot:
        move.w  %d0,(%a0)
        addq.w  #8,%a0
fi_slot_next:
        dbra    %d1,fi_slot
        movea.l H_MRES(%a5),%a0         | no matrix run yet
        move.w  H_NMAT(%a5),%d1
        bra.s   fi_mres_next
fi_mres:
        move.w  %d0,(%a0)
        lea     28(%a0),%a0
fi_mres_next:
        dbra    %d1,fi_mres
        movea.l H_MATS(%a5),%a6

| the chain: place each matrix on its anchor's centre (or its fixed place) and scan it
mat_loop:
        move.w  G_CUR(%a5),%d0
        cmp.w   H_NMAT(%a5),%d0
        bge.w   field_done
        move.w  M_ANCHOR(%a6),%d0
        bmi.s   mat_fixed
        lsl.w   #3,%d0
        lea     SLOTS(%a5),%a0
        adda.w  %d0,%a0
        tst.w   (%a0)
        beq.w   mat_skip                | the anchor was not found: not placed
        move.w  2(%a0),%d0
        add.w   M_QR(%a6),%d0
        asr.w   #1,%d0                  | floor(row + offset + 0.5)
        move.w  4(%a0),%d1
        add.w   M_QC(%a6),%d1
        asr.w   #1,%d1
        bra.s   mat_placed
mat_fixed:
        move.w  M_QR(%a6),%d0
        move.w  M_QC(%a6),%d1
mat_placed:
        move.w  %d0,W_REFR(%a5)
        move.w  %d1,W_REFC(%a5)
        muls.w  #768,%d0
        ext.l   %d1
        add.l   %d1,%d0
        add.l   G_BASE(%a5),%d0
        move.l  %d0,W_RADDR(%a5)
        clr.w   W_START(%a5)
        clr.w   W_FOUND(%a5)
        lea     W_AREAS(%a5),%a0        | the areas of the earlier markers it excludes
        moveq   #0,%d2
        move.w  M_NEXCL(%a6),%d1
        movea.l M_EXCL(%a6),%a2
        bra.s   mat_ex_next
mat_ex:
        move.w  (%a2)+,%d0
        lsl.w   #3,%d0
        lea     SLOTS(%a5),%a3
        adda.w  %d0,%a3
        tst.w   (%a3)
        beq.s   mat_ex_next
        move.l  2(%a3),(%a0)+           | its 2 * row and 2 * col
        addq.w  #1,%d2
mat_ex_next:
        dbra    %d1,mat_ex
        move.w  %d2,W_NAREA(%a5)

| scan from the next point to the first white one
scan:
        move.w  W_FOUND(%a5),%d0
        cmp.w   M_WANT(%a6),%d0
        bge.w   mat_done
        move.w  W_START(%a5),%d0
        move.w  M_N(%a6),%d2
        sub.w   %d0,%d2                 | points left
        ble.w   mat_done
        subq.w  #1,%d2
        moveq   #0,%d1
        move.w  %d0,%d1
        lsl.l   #2,%d1
        movea.l M_OFFS(%a6),%a0
        adda.l  %d1,%a0
        movea.l W_RADDR(%a5),%a2
        bsr.w   table_next
        bne.s   hit
        move.w  M_N(%a6),%d0            | none: every point left was read
        move.w  %d0,%d1
        sub.w   W_START(%a5),%d1
        ext.l   %d1
        add.l   %d1,G_PROBES(%a5)
        move.w  %d0,W_START(%a5)
        bra.w   mat_done
hit:
        move.l  %a0,%d0                 | A0 is past the white point's offset
        sub.l   M_OFFS(%a6),%d0
        lsr.l   #2,%d0                  | its index + 1
        move.w  %d0,%d1
        sub.w   W_START(%a5),%d1
        ext.l   %d1
        add.l   %d1,G_PROBES(%a5)
        move.w  %d0,W_START(%a5)
        lsl.l   #2,%d0
        movea.l M_RC(%a6),%a0
        lea     -4(%a0,%d0.l),%a0
        move.w  (%a0)+,%d0
        add.w   W_REFR(%a5),%d0         | the white point's row
        move.w  (%a0),%d1
        add.w   W_REFC(%a5),%d1         | and col

| inside an exclusion area (3.5)?  |2 dr| <= R and |2 dc| <= W[|2 dr|]
        move.w  W_NAREA(%a5),%d7
        beq.s   keep
        subq.w  #1,%d7
        lea     W_AREAS(%a5),%a0
        movea.l M_EXW(%a6),%a3
        move.w  %d0,%d4
        add.w   %d4,%d4
        move.w  %d1,%d5
        add.w   %d5,%d5
ex_area:
        addq.l  #1,G_EXCL(%a5)
        move.w  %d4,%d2
        sub.w   (%a0)+,%d2
        bpl.s   ex_dr
        neg.w   %d2
ex_dr:
        move.w  %d5,%d3
        sub.w   (%a0)+,%d3
        bpl.s   ex_dc
        neg.w   %d3
ex_dc:
        cmp.w   M_EXR(%a6),%d2
        bgt.s   ex_next
        add.w   %d2,%d2
        cmp.w   0(%a3,%d2.w),%d3
        ble.w   scan                    | inside: this white point is ignored
ex_next:
        dbra    %d7,ex_area

| a marker: its slot, then a helper's point or the centre of Fig. 3
keep:
        move.w  M_SLOT(%a6),%d2
        add.w   W_FOUND(%a5),%d2
        lsl.w   #3,%d2
        lea     SLOTS(%a5),%a3
        adda.w  %d2,%a3
        tst.w   M_HELPER(%a6)
        beq.s   do_centre
        add.w   %d0,%d0
        add.w   %d1,%d1
        move.w  %d0,2(%a3)
        move.w  %d1,4(%a3)
        move.w  #1,(%a3)
        bra.s   found
do_centre:
        move.l  %a3,-(%sp)
        movea.l G_BASE(%a5),%a1
        move.w  H_LIMC(%a5),%d3
        move.w  H_LIMR(%a5),%d4
        lea     W_CBUF(%a5),%a4
        bsr.w   centre_chords
        movea.l (%sp)+,%a3
        addq.l  #1,G_CENTRES(%a5)
        movea.l %a4,%a0                 | the pixels its six runs read
        moveq   #0,%d2
        move.w  %d3,%d6
        bsr.s   reads
        bsr.s   reads
        move.w  %d4,%d6
        bsr.s   reads
        bsr.s   reads
        move.w  %d3,%d6
        bsr.s   reads
        bsr.s   reads
        ext.l   %d2
        add.l   %d2,G_PIXELS(%a5)
        add.w   %d0,%d0                 | 2 * centre row = 2 P's row + down - up
        add.w   6(%a4),%d0
        sub.w   4(%a4),%d0
        move.w  12(%a4),%d1             | 2 * centre col = 2 mc + right2 - left2
        add.w   %d1,%d1
        add.w   10(%a4),%d1
        sub.w   8(%a4),%d1
        move.w  %d0,2(%a3)
        move.w  %d1,4(%a3)
        move.w  #1,(%a3)
        move.w  W_NAREA(%a5),%d2        | its exclusion area
        lsl.w   #2,%d2
        lea     W_AREAS(%a5),%a0
        move.w  %d0,0(%a0,%d2.w)
        move.w  %d1,2(%a0,%d2.w)
        addq.w  #1,W_NAREA(%a5)
found:
        bsr.s   cur_result
        move.w  W_FOUND(%a5),%d2
        add.w   %d2,%d2
        move.w  W_START(%a5),MR_SEG(%a3,%d2.w)
        addq.w  #1,W_FOUND(%a5)
        bra.w   scan

| reads: add a run's pixels read to D2.w: its count (A0)+, and its black end unless at D6.w
reads:
        move.w  (%a0)+,%d5
        add.w   %d5,%d2
        cmp.w   %d6,%d5
        bge.s   reads_end
        addq.w  #1,%d2
reads_end:
        rts

| cur_result: A3 -> the result of the matrix being run (uses D7)
cur_result:
        move.w  G_CUR(%a5),%d7
        mulu.w  #28,%d7
        movea.l H_MRES(%a5),%a3
        adda.l  %d7,%a3
        rts

mat_skip:
        bsr.s   cur_result
        move.w  #2,(%a3)
        clr.w   W_FOUND(%a5)
        bra.s   mat_end
mat_done:
        bsr.s   cur_result
        move.w  #1,(%a3)
mat_end:
        move.w  W_FOUND(%a5),MR_FOUND(%a3)
        move.l  G_PROBES(%a5),MR_PROBES(%a3)
        move.l  G_PIXELS(%a5),MR_PIXELS(%a3)
        lea     M_SIZE(%a6),%a6
        addq.w  #1,G_CUR(%a5)
        bra.w   mat_loop
field_done:
        movem.l (%sp)+,%d0-%d7/%a0-%a6
        rte
