; Stacking: the thesis' `pickplace` (Table 3.1) generalised to towers.
; A support is a place on the table or a block.  `pickplace ?from ?to ?block` moves the clear
; ?block from its support ?from onto the clear support ?to (a place, or the top of a stack).
(define (domain stacking)
  (:requirements :strips :typing :equality)
  (:types support - object
          place block - support)
  (:predicates (on ?block - block ?support - support)
               (clear ?support - support))
  (:action pickplace
    :parameters (?from - support ?to - support ?block - block)
    :precondition (and (on ?block ?from) (clear ?block) (clear ?to) (not (= ?to ?block)))
    :effect (and (on ?block ?to) (clear ?from)
                 (not (on ?block ?from)) (not (clear ?to)))))
