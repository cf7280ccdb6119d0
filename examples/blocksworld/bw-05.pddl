; Five blocks in two towers, rebuilt as one: E on D on C on B on A.
(define (problem BW-05)
(:domain BLOCKS)
(:objects A B C D E)
(:INIT (CLEAR C) (CLEAR E) (ONTABLE A) (ON B A) (ON C B) (ONTABLE D) (ON E D) (HANDEMPTY))
(:goal (AND (ON E D) (ON D C) (ON C B) (ON B A)))
)
