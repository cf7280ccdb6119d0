; NOT an IPC instance (see problem.pddl): a 3x2 board, depot and robot at pos-0-0, towers of height 1
; at pos-1-1 and pos-2-1, written in the format of the IPC-2018 Termes generator.
(define (problem termes-small-3x2x1-two-towers)
(:domain termes)
(:objects
    n0 - numb
    n1 - numb
    pos-0-0 - position
    pos-0-1 - position
    pos-1-0 - position
    pos-1-1 - position
    pos-2-0 - position
    pos-2-1 - position
)
(:init
    (height pos-0-0 n0)
    (height pos-0-1 n0)
    (height pos-1-0 n0)
    (height pos-1-1 n0)
    (height pos-2-0 n0)
    (height pos-2-1 n0)
    (at pos-0-0)
    (SUCC n1 n0)
    (NEIGHBOR pos-0-0 pos-1-0)
    (NEIGHBOR pos-0-0 pos-0-1)
    (NEIGHBOR pos-0-1 pos-1-1)
    (NEIGHBOR pos-0-1 pos-0-0)
    (NEIGHBOR pos-1-0 pos-0-0)
    (NEIGHBOR pos-1-0 pos-2-0)
    (NEIGHBOR pos-1-0 pos-1-1)
    (NEIGHBOR pos-1-1 pos-0-1)
    (NEIGHBOR pos-1-1 pos-2-1)
    (NEIGHBOR pos-1-1 pos-1-0)
    (NEIGHBOR pos-2-0 pos-1-0)
    (NEIGHBOR pos-2-0 pos-2-1)
    (NEIGHBOR pos-2-1 pos-1-1)
    (NEIGHBOR pos-2-1 pos-2-0)
    (IS-DEPOT pos-0-0)
)
(:goal
(and
    (height pos-0-0 n0)
    (height pos-0-1 n0)
    (height pos-1-0 n0)
    (height pos-1-1 n1)
    (height pos-2-0 n0)
    (height pos-2-1 n1)
    (not (has-block))
)
)
)
