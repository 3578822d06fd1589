name: caféÿþ
