; line.asm -- scan-convert vectors into an 8-bit frame buffer: one thread per run of a vector's pixels.
;
; The binning (firmware.sm.renderer.SMRenderer.work_items) clips each vector to the frame buffer
; and cuts what is inside into runs of at most 64 pixels (RUN_PIXELS); thread k walks run k.  Work item k, as
; 8 words: field f of the 32 threads of one warp are 32 consecutive words (the warp's 8 fields
; are 1 KiB: each load of a field is one 128-byte line), item k's field f at byte
;   c[0] + 1024 (k >> 5) + 128 f + 4 (k & 31):
;   f0 n          pixels to write (0: a padding thread)
;   f1 address    byte address of the run's first pixel in the frame buffer
;   f2 major      byte step of the major axis (+-1 or +-bytes per row; a diagonal: both)
;   f3 minor      byte step of the minor axis, taken when the fraction carries
;   f4 K          the minor axis's slope as a 32-bit fraction: ceil(2^32 m / M)
;   f5 fraction   the run's first pixel's remainder as a 32-bit fraction
;   f6 pattern    the line style: 0xFFFFFFFF solid; else bit 31 of (pattern << (pixels left)) says
;                 whether the pixel is written
;   f7 colour     the colour index written (one byte per pixel)
; Parameters: c[0] the work items' byte address.
;
; The minor axis moves when the fraction wraps (it becomes smaller than K: an unsigned compare):
; the controller chose K and the run's first fraction so that these are exactly the pixels of
; firmware.scan_convert's closed form floor((2 i m + M - 1) / (2 M)).  No clip tests (the runs are
; inside), one address register.  Solid runs write four pixels a turn while four are left, then
; one a turn (5.75 warp instructions a pixel in the first loop: no pixel is guarded, so a warp's
; stores have all its lanes); styled runs one a turn.

        S2R   R0, SR_GTID
        SHR   R1, R0, 5             ; my warp's item group
        SHL   R0, R0, 2
        LDC   R2, c[0]
        IADD  R0, R0, R2
        MOVI  R3, 896               ; 1024 - 128
        IMAD  R0, R1, R3, R0        ; my item's first field
        LDG   R4, [R0+0]            ; n
        LDG   R5, [R0+128]          ; address
        LDG   R6, [R0+256]          ; major step
        LDG   R7, [R0+384]          ; minor step
        LDG   R8, [R0+512]          ; K
        LDG   R9, [R0+640]          ; fraction
        LDG   R10, [R0+768]         ; pattern
        LDG   R11, [R0+896]         ; colour
        MOVI  R31, 0
        ISETP.LE P0, R4, R31
    @P0 EXIT                        ; a padding thread
        MOVI  R30, -1
        ISETP.NE P1, R10, R30
    @P1 BRA   styled
        MOVI  R26, 4
        ISETP.LT P1, R4, R26
    @P1 BRA   tail
solid:  STB   [R5+0], R11           ; four pixels a turn while four are left
        IADD  R12, R5, R6           ; step the major axis (the next address in the next register:
        IADD  R9, R9, R8            ;   no store's address is overwritten before the turn's end)
        ISETP.LT.U P3, R9, R8
    @P3 IADD  R12, R12, R7          ; and the minor one when the fraction wraps
        STB   [R12+0], R11
        IADD  R13, R12, R6
        IADD  R9, R9, R8
        ISETP.LT.U P3, R9, R8
    @P3 IADD  R13, R13, R7
        STB   [R13+0], R11
        IADD  R14, R13, R6
        IADD  R9, R9, R8
        ISETP.LT.U P3, R9, R8
    @P3 IADD  R14, R14, R7
        STB   [R14+0], R11
        IADD  R5, R14, R6
        IADD  R9, R9, R8
        ISETP.LT.U P3, R9, R8
    @P3 IADD  R5, R5, R7
        IADD  R4, R4, -4
        ISETP.GE P1, R4, R26
    @P1 BRA   solid
tail:   ISETP.LE P1, R4, R31
    @P1 EXIT                        ; a multiple of four: done
one:    STB   [R5+0], R11           ; then one a turn
        IADD  R5, R5, R6
        IADD  R9, R9, R8
        ISETP.LT.U P3, R9, R8
    @P3 IADD  R5, R5, R7
        IADD  R4, R4, -1
        ISETP.GT P1, R4, R31
    @P1 BRA   one
        EXIT
styled: SHL   R2, R10, R4           ; the style's bit for this pixel: bit 31
        ISETP.LT P2, R2, R31
    @P2 STB   [R5+0], R11
        IADD  R5, R5, R6
        IADD  R9, R9, R8
        ISETP.LT.U P3, R9, R8
    @P3 IADD  R5, R5, R7
        IADD  R4, R4, -1
        ISETP.GT P1, R4, R31
    @P1 BRA   styled
        EXIT
