; NOT an IPC domain: no competition blocks world uses :equality (the IPC-2000 ones are the 4-operator
; pick-up/put-down/stack/unstack domain under :strips).  This is the textbook blocks world of Russell and
; Norvig, "Artificial Intelligence: A Modern Approach" (3rd ed., Fig. 10.3): Move(b, x, y) with
; b ≠ x, b ≠ y, x ≠ y, and MoveToTable(b, x), written for the tests in the usual typed PDDL with a
; Table constant (of the root type: unified-planning's reader would clash a type `table` with it);
; the inequalities are what keep (move b table b) from putting a block on itself.
(define (domain blocksworld-aima)
  (:requirements :strips :equality :typing)
  (:types block)
  (:constants Table)
  (:predicates (on ?x - block ?y - object)
               (clear ?x - object))

  (:action move
    :parameters (?b - block ?x - object ?y - block)
    :precondition (and (on ?b ?x) (clear ?b) (clear ?y)
                       (not (= ?b ?x)) (not (= ?b ?y)) (not (= ?x ?y)))
    :effect (and (on ?b ?y) (clear ?x)
                 (not (on ?b ?x)) (not (clear ?y))))

  (:action move_to_table
    :parameters (?b - block ?x - block)
    :precondition (and (on ?b ?x) (clear ?b) (not (= ?b ?x)))
    :effect (and (on ?b Table) (clear ?x)
                 (not (on ?b ?x)))))
