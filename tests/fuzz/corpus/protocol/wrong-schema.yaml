schema: mvhsi.protocol/2
