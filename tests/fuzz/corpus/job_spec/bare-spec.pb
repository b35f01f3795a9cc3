
domains/office
j