; Grid rearrangement: the task domain of the thesis (Table 3.1, §3).
; A cell holds exactly one thing: a cube, or the constant `air` when it is empty.
; `pickplace ?from ?to ?cube` moves ?cube from cell ?from onto the empty cell ?to.
; Types (allowed by the :typing requirement of Table 2.1) only restrict grounding to
; cells and cubes; the preconditions and effects are those of Table 3.1.
(define (domain grid-rearrangement)
  (:requirements :strips :typing)
  (:types cell content - object
          cube - content)
  (:constants air - content)
  (:predicates (on ?cell - cell ?obj - content))
  (:action pickplace
    :parameters (?from - cell ?to - cell ?cube - cube)
    :precondition (and (on ?to air)
                       (on ?from ?cube))
    :effect (and (on ?from air) (on ?to ?cube)
                 (not (on ?to air)) (not (on ?from ?cube)))))
