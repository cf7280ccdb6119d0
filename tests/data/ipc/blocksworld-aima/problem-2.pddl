; Four blocks: turn the tower A on B on C on D upside down.
(define (problem reverse-four)
  (:domain blocksworld-aima)
  (:objects A B C D - block)
  (:init (on A B) (on B C) (on C D) (on D Table)
         (clear A) (clear Table))
  (:goal (and (on D C) (on C B) (on B A))))
