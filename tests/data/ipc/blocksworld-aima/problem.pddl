; The Sussman anomaly (AIMA 3rd ed., Fig. 10.4): C on A, A and B on the table; build A on B on C.
(define (problem sussman-anomaly)
  (:domain blocksworld-aima)
  (:objects A B C - block)
  (:init (on A Table) (on B Table) (on C A)
         (clear B) (clear C) (clear Table))
  (:goal (and (on A B) (on B C))))
