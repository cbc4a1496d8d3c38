; line.asm -- scan-convert vectors into an 8-bit frame buffer: one thread per vector.
;
; Work item (8 words, 32 bytes, written by firmware.sm.renderer):
;   +0 x0  +4 y0  +8 x1  +12 y1       end points in frame-buffer pixels (column, row)
;   +16 skip                          1: the first pixel is the last vector's end (joined): not written
;   +20 colour                        the colour index written (one byte per pixel)
;   +24 pattern                       line-style bits repeated to 32 and turned so that bit (i mod 32)
;                                     says whether pixel i of this vector is written (1) by the style
;   +28 0                             (reserved)
; Parameters: c[0] vectors, c[1] work items' byte address, c[2] frame buffer's byte address,
;             c[3] bytes per row, c[4] width, c[5] height.
;
; Bresenham without division: step i of the major axis moves the minor axis when the running
; remainder of 2 i m + M - 1 over 2 M wraps -- the same pixels as firmware.scan_convert's
; closed form floor((2 i m + M - 1) / (2 M)): the pixel nearest the line, ties to the smaller offset.
; A joined vector starts its loop at pixel 1; the style bit of pixel i is the pattern shifted by
; i (shift amounts are taken mod 32), so the loop keeps no phase.  The loop draws two pixels a
; turn (the second masked off past the vector's end): half the branches.

        S2R   R0, SR_GTID
        LDC   R1, c[0]
        ISETP.GE P0, R0, R1
    @P0 EXIT                        ; threads past the last vector
        MOVI  R31, 0                ; zero
        SHL   R2, R0, 5
        LDC   R3, c[1]
        IADD  R2, R2, R3            ; my work item
        LDG   R4, [R2+0]            ; x
        LDG   R5, [R2+4]            ; y
        LDG   R6, [R2+8]
        LDG   R7, [R2+12]
        LDG   R8, [R2+16]           ; skip
        LDG   R9, [R2+20]           ; colour
        LDG   R10, [R2+24]          ; pattern bits
        ISUB  R13, R6, R4           ; dx
        ISUB  R14, R7, R5           ; dy
        ISUB  R15, R31, R13
        IMAX  R15, R15, R13         ; |dx|
        ISUB  R16, R31, R14
        IMAX  R16, R16, R14         ; |dy|
        IMAX  R17, R13, -1
        IMIN  R17, R17, 1           ; sx
        IMAX  R18, R14, -1
        IMIN  R18, R18, 1           ; sy
        IMAX  R19, R15, R16         ; M: pixels - 1
        IMIN  R20, R15, R16         ; m
        ISETP.GE P1, R15, R16       ; x is the major axis
        SELP  R21, R17, R31, P1     ; major step x
        SELP  R22, R31, R18, P1     ; major step y
        SELP  R23, R31, R17, P1     ; minor step x
        SELP  R24, R18, R31, P1     ; minor step y
        IADD  R25, R19, -1          ; remainder: M - 1
        SHL   R20, R20, 1           ; 2 m
        SHL   R26, R19, 1           ; 2 M
        MOV   R27, R8               ; i: from the first pixel written (1 when joined)
        ISETP.GT P6, R27, R19
    @P6 EXIT                        ; a joined vector of one pixel: nothing to write
        ISETP.NE P5, R8, R31        ; joined: step over the first pixel
    @P5 IADD  R4, R4, R21
    @P5 IADD  R5, R5, R22
    @P5 IADD  R25, R25, R20
        ISETP.GE P3, R25, R26       ; (M - 1 < 2 M: never true for a lane that did not step)
    @P3 IADD  R4, R4, R23
    @P3 IADD  R5, R5, R24
    @P3 ISUB  R25, R25, R26
        LDC   R28, c[2]
        LDC   R29, c[3]
        LDC   R30, c[4]
        LDC   R1, c[5]
loop:   SHR   R2, R10, R27          ; the style's bit for pixel i
        AND   R2, R2, 1
        ISETP.NE P4, R2, R31
    @P4 ISETP.LT.U P4, R4, R30      ; clipped to the frame buffer
    @P4 ISETP.LT.U P4, R5, R1
        IMAD  R3, R5, R29, R28
        IADD  R3, R3, R4
    @P4 STB   [R3+0], R9            ; one pixel
        IADD  R4, R4, R21           ; step the major axis
        IADD  R5, R5, R22
        IADD  R25, R25, R20
        ISETP.GE P3, R25, R26
    @P3 IADD  R4, R4, R23           ; and the minor one when the remainder wraps
    @P3 IADD  R5, R5, R24
    @P3 ISUB  R25, R25, R26
        IADD  R27, R27, 1
        ISETP.LE P1, R27, R19
        SHR   R2, R10, R27          ; pixel i + 1, if the vector has it
        AND   R2, R2, 1
    @!P1 MOVI R2, 0                 ; past the vector's end: nothing
        ISETP.NE P4, R2, R31
    @P4 ISETP.LT.U P4, R4, R30      ; clipped to the frame buffer
    @P4 ISETP.LT.U P4, R5, R1
        IMAD  R3, R5, R29, R28
        IADD  R3, R3, R4
    @P4 STB   [R3+0], R9            ; a second pixel
        IADD  R4, R4, R21           ; step the major axis
        IADD  R5, R5, R22
        IADD  R25, R25, R20
        ISETP.GE P3, R25, R26
    @P3 IADD  R4, R4, R23           ; and the minor one when the remainder wraps
    @P3 IADD  R5, R5, R24
    @P3 ISUB  R25, R25, R26
        IADD  R27, R27, 1
        ISETP.LE P1, R27, R19
    @P1 BRA   loop
        EXIT
