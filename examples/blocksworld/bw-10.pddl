; Ten blocks spread on the table built into one tower, J at the bottom.
(define (problem BW-10)
(:domain BLOCKS)
(:objects A B C D E F G H I J)
(:INIT (CLEAR A) (CLEAR B) (CLEAR C) (CLEAR D) (CLEAR E) (CLEAR F) (CLEAR G) (CLEAR H) (CLEAR I)
 (CLEAR J) (ONTABLE A) (ONTABLE B) (ONTABLE C) (ONTABLE D) (ONTABLE E) (ONTABLE F) (ONTABLE G)
 (ONTABLE H) (ONTABLE I) (ONTABLE J) (HANDEMPTY))
(:goal (AND (ON A B) (ON B C) (ON C D) (ON D E) (ON E F) (ON F G) (ON G H) (ON H I) (ON I J)))
)
