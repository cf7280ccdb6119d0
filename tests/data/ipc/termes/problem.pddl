; NOT an IPC instance: the smallest IPC-2018 Termes problem (termes-opt18-strips/p01.pddl, 4x3 board,
; towers up to height 3) takes Fast Downward's A* + LM-cut about 9 s.  This one is written for the tests in
; the generator's format (objects, init, NEIGHBOR relation and goal as in p01): a 3x2 board, depot and
; robot at pos-0-0, one tower of height 2 at pos-2-1; the goal, as in every Termes instance, says
; (not (has-block)).
(define (problem termes-small-3x2x2-one-tower)
(:domain termes)
(:objects
    n0 - numb
    n1 - numb
    n2 - numb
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
    (SUCC n2 n1)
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
    (height pos-1-1 n0)
    (height pos-2-0 n0)
    (height pos-2-1 n2)
    (not (has-block))
)
)
)
